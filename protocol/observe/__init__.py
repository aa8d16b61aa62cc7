"""Observers of the wire: the monitor's model and screen, the MCAP recorder and replay,
and the round renderer. They need only `protocol` (plus rich, mcap, OpenCV), so any
host can watch a world without the env's or the robots' code."""
