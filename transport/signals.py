"""How every process of the system is stopped: SIGTERM or SIGINT sets an event, and the
process finishes what it writes, closes its Zenoh session and exits 0."""

from __future__ import annotations

import signal
import threading

__all__ = ["stop_on_signals"]


def stop_on_signals() -> threading.Event:
    """An event set by SIGINT or SIGTERM, so a command finishes its file and closes its session."""
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    return stop
