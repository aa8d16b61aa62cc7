"""A background thread that runs a function at a fixed interval until stopped: the
periodic publications (trace batches, robot states, the world snapshot)."""

from __future__ import annotations

import logging
import threading
from typing import Callable

__all__ = ["Ticker"]

log = logging.getLogger(__name__)


class Ticker:
    def __init__(self, interval: float, fn: Callable[[], None], name: str = "ticker") -> None:
        if interval <= 0:
            raise ValueError(f"interval: must be > 0 seconds, got {interval}")
        self.interval, self.fn = interval, fn
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        failing = False
        while not self._stop.wait(self.interval):
            try:
                self.fn()
                failing = False
            except Exception:  # a failed publication must not end the ticks; the next one retries
                if not failing:  # said once per run of failures, not every tick
                    log.exception("%s: a periodic publication failed; retrying every %g s", self._thread.name,
                                  self.interval)
                failing = True

    def close(self) -> None:
        """Stop, and run the function one last time so nothing gathered is left behind."""
        if self._stop.is_set():
            return
        self._stop.set()
        self._thread.join(timeout=5)
        try:
            self.fn()
        except Exception:
            log.exception("%s: the last publication failed", self._thread.name)
