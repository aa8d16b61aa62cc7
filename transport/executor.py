"""One flow of control per process (docs/architecture.md §6), as rclpy's single-threaded
executor has it: the transport's callbacks do not touch a service's state, they hand their
message to the executor, and the thread that spins the executor runs the handlers one at a
time, with the timers between them. State that only handlers and timers touch needs no lock.

A service that waits (a robot asleep until its list comes) spins its executor while it waits
(`spin_until`), so it answers calls and keeps its timers in the meantime; nothing else runs its
handlers. Any thread may `post` work or `stop` the executor.
"""

from __future__ import annotations

import heapq
import itertools
import logging
import queue
import threading
import time
from concurrent.futures import Future
from typing import Any, Callable, TypeVar

__all__ = ["Executor", "Timer"]

log = logging.getLogger(__name__)

T = TypeVar("T")
_WAKE = (None, ())  # what `stop` posts so that a spinning thread looks at its flag


class Timer:
    """A timer of an `Executor`: ``fn`` once after ``delay`` s, or every ``interval`` s."""

    __slots__ = ("fn", "interval", "due", "cancelled", "failing")

    def __init__(self, fn: Callable[[], object], due: float, interval: float | None) -> None:
        self.fn, self.due, self.interval, self.cancelled = fn, due, interval, False
        self.failing = False  # a periodic timer's last run failed: the next failure is not told again

    def cancel(self) -> None:
        self.cancelled = True


class Executor:
    def __init__(self, name: str = "executor") -> None:
        self.name = name
        self._queue: queue.SimpleQueue[tuple[Callable[..., object] | None, tuple[Any, ...]]] = queue.SimpleQueue()
        self._timers: list[tuple[float, int, Timer]] = []
        self._order = itertools.count()
        self._stopped = threading.Event()
        self.thread: threading.Thread | None = None  # the thread spinning now (None: nobody)
        self._spinner: threading.Thread | None = None

    # -- from any thread ------------------------------------------------------------
    def post(self, fn: Callable[..., object], *args: Any) -> None:
        """Run ``fn(*args)`` on the executor, after what is already posted."""
        self._queue.put((fn, args))

    def call(self, fn: Callable[[], T], timeout: float | None = None) -> T:
        """Run ``fn()`` on the executor and return its result (inline when called from the
        spinning thread, or when nobody spins)."""
        if self.thread is None or threading.current_thread() is self.thread:
            return fn()
        done: Future[T] = Future()

        def run() -> None:
            try:
                done.set_result(fn())
            except BaseException as exc:  # the caller gets it, the executor goes on
                done.set_exception(exc)

        self.post(run)
        return done.result(timeout)

    def stop(self) -> None:
        """End `spin` (and make every `spin_until` return False) once the current handler returns."""
        self._stopped.set()
        self._queue.put(_WAKE)

    @property
    def stopped(self) -> bool:
        return self._stopped.is_set()

    # -- timers (from the spinning thread, or before it spins) ---------------------
    def after(self, delay: float, fn: Callable[[], object]) -> Timer:
        return self._schedule(Timer(fn, time.monotonic() + delay, None))

    def every(self, interval: float, fn: Callable[[], object]) -> Timer:
        if interval <= 0:
            raise ValueError(f"interval: must be > 0 seconds, got {interval}")
        return self._schedule(Timer(fn, time.monotonic() + interval, interval))

    def _schedule(self, timer: Timer) -> Timer:
        heapq.heappush(self._timers, (timer.due, next(self._order), timer))
        return timer

    # -- spinning ---------------------------------------------------------------------
    def spin_until(self, done: Callable[[], bool], timeout: float | None = None) -> bool:
        """Run handlers and timers until ``done()`` holds (True), ``timeout`` seconds pass or the
        executor is stopped (False). May be nested in a handler, as a wait is."""
        outer, self.thread = self.thread, threading.current_thread()
        deadline = None if timeout is None else time.monotonic() + timeout
        get, timers = self._queue.get, self._timers
        try:
            while not done():
                if self._stopped.is_set():
                    return False
                now = time.monotonic()
                while timers and timers[0][0] <= now:
                    self._fire(heapq.heappop(timers)[2], now)
                    if done():
                        return True
                wait = deadline - now if deadline is not None else None
                if timers:
                    to_timer = timers[0][0] - now
                    wait = to_timer if wait is None else min(wait, to_timer)
                if wait is not None and wait <= 0:
                    if deadline is not None and now >= deadline:
                        return done()
                    continue
                try:
                    fn, args = get(timeout=wait)
                except queue.Empty:
                    continue
                if fn is not None:
                    self._run(fn, args)
            return True
        finally:
            self.thread = outer

    def spin(self) -> None:
        """Run handlers and timers until `stop`."""
        self.spin_until(lambda: False)

    def spin_in_thread(self) -> threading.Thread:
        """Spin on a thread of its own (a harness of several services in one process); `close` joins it."""
        self._spinner = threading.Thread(target=self.spin, name=self.name, daemon=True)
        self._spinner.start()
        return self._spinner

    def close(self, timeout: float = 10.0) -> None:
        """Stop, join a thread `spin_in_thread` started, and run what was posted meanwhile."""
        self.stop()
        if self._spinner is not None and self._spinner is not threading.current_thread():
            self._spinner.join(timeout)
        while True:
            try:
                fn, args = self._queue.get_nowait()
            except queue.Empty:
                return
            if fn is not None:
                self._run(fn, args)

    def _fire(self, timer: Timer, now: float) -> None:
        if timer.cancelled:
            return
        if timer.interval is None:
            self._run(timer.fn, ())
            return
        timer.due = now + timer.interval  # the next tick counts from now: a late tick does not bunch up
        self._schedule(timer)
        try:
            timer.fn()
            timer.failing = False
        except Exception:  # a failed publication must not end the ticks; told once per run of failures
            if not timer.failing:
                log.exception("%s: a periodic publication failed; retrying every %g s", self.name, timer.interval)
            timer.failing = True

    def _run(self, fn: Callable[..., object], args: tuple[Any, ...]) -> None:
        try:
            fn(*args)
        except Exception:  # a handler's bug must not end the process's flow of control
            log.exception("%s: a handler failed", self.name)
