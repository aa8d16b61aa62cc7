"""The Pioneer 3-DX / 3-AT driver over the ARCOS serial protocol (docs/architecture.md §7):
packets, SIPs and odometry, a client with a reader thread and safety timeouts, odometry fused
with the overhead camera's fixes, and a protocol-faithful emulator on a pseudo-terminal. The
robot agent's Pioneer body drives through it."""
