"""The Pioneer 3-DX / 3-AT hardware backend over the ARCOS serial protocol
(`../shared/reference/arcos.md`): packets, SIPs and odometry, a client with a reader
thread and safety timeouts, and a protocol-faithful emulator on a pseudo-terminal."""
