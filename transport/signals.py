"""How every process of the system is stopped: SIGTERM or SIGINT sets an event (and wakes the
process's executor, if it has one), and the process finishes what it writes, closes its Zenoh
session and exits."""

from __future__ import annotations

import signal
import threading
from typing import Callable

__all__ = ["stop_on_signals"]


def stop_on_signals(*also: Callable[[], None]) -> threading.Event:
    """An event set by SIGINT or SIGTERM, which then calls each of ``also`` (e.g. an executor's
    ``stop``), so a command finishes its file and closes its session."""
    stop = threading.Event()

    def handle(*_: object) -> None:
        stop.set()
        for fn in also:
            fn()

    signal.signal(signal.SIGTERM, handle)
    signal.signal(signal.SIGINT, handle)
    return stop
