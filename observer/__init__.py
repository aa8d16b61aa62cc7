"""Observers of the wire: the monitor's model and screen, the record and replay processes,
and the round renderer. They need only `protocol` (plus rich, mcap, OpenCV; the MCAP log
format itself is `protocol.mcap_log`), so any host can watch a world without the env's or
the robots' code."""
