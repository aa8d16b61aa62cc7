"""Observers of the wire: the monitor's model and screen, the record and replay processes, the
round renderer and the Foxglove bridge. They need the contract, the transport and the world's
picture, never the env's or the robots' code, so any host can watch a world."""
