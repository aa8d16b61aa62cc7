"""A background thread that runs a function at a fixed interval until stopped: the
periodic publications (trace batches, robot states, the world snapshot)."""

from __future__ import annotations

import threading
from typing import Callable

__all__ = ["Ticker"]


class Ticker:
    def __init__(self, interval: float, fn: Callable[[], None], name: str = "ticker") -> None:
        if interval <= 0:
            raise ValueError(f"interval: must be > 0 seconds, got {interval}")
        self.interval, self.fn = interval, fn
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.wait(self.interval):
            try:
                self.fn()
            except Exception:  # a failed publication must not end the ticks; the next one retries
                pass

    def close(self) -> None:
        """Stop, and run the function one last time so nothing gathered is left behind."""
        if self._stop.is_set():
            return
        self._stop.set()
        self._thread.join(timeout=5)
        try:
            self.fn()
        except Exception:
            pass
