"""One flow of control per process (docs/architecture.md §6), as rclpy's single-threaded
executor has it: the transport's callbacks do not touch a service's state, they hand their
message to the executor, which runs the handlers one at a time, with the timers between them.
State that only handlers and timers touch needs no lock.

By default the thread that spins the executor runs the handlers. A service whose every piece
of work is a handler (the env) makes its executor ``where_it_lands``: work that arrives while
no other work runs is run at once on the thread it arrived on, so a message costs no wake-up of
the spinning thread; a lock held by whoever runs the work keeps it one piece at a time.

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
from collections import deque
from concurrent.futures import Future
from contextlib import contextmanager
from typing import Any, Callable, Iterator, TypeVar

__all__ = ["Executor", "Timer"]

log = logging.getLogger(__name__)

T = TypeVar("T")


class Timer:
    """A timer of an `Executor`: ``fn`` once after ``delay`` s, or every ``interval`` s."""

    __slots__ = ("fn", "interval", "due", "cancelled", "failing")

    def __init__(self, fn: Callable[[], object], due: float, interval: float | None) -> None:
        self.fn, self.due, self.interval, self.cancelled = fn, due, interval, False
        self.failing = False  # a periodic timer's last run failed: the next failure is not told again

    def cancel(self) -> None:
        self.cancelled = True


class Executor:
    """``where_it_lands``: work posted while nobody runs the executor's work runs at once on the
    posting thread (a Zenoh callback's), after what was posted before it, instead of waking the
    spinning thread; the spinning thread then only fires the timers and runs what was posted
    while somebody else held the work. Either way one piece of work runs at a time, in order."""

    def __init__(self, name: str = "executor", *, where_it_lands: bool = False) -> None:
        self.name = name
        self.where_it_lands = where_it_lands
        self._work: deque[tuple[Callable[..., object], tuple[Any, ...]]] = deque()
        self._spinner_work: deque[tuple[Callable[..., object], tuple[Any, ...]]] = deque()  # for the spinning thread
        self._wake: queue.SimpleQueue[None] = queue.SimpleQueue()  # a token per posting the spinner must look at
        self._owner = threading.Lock()  # held by whoever runs the executor's work
        self._timers: list[tuple[float, int, Timer]] = []
        self._order = itertools.count()
        self._stopped = threading.Event()
        self._spinning = 0  # threads inside `spin_until`
        self._awaiting = 0  # of them, those waiting for a condition (not `spin`): work run elsewhere wakes them
        self._spin_thread: threading.Thread | None = None
        self.thread: threading.Thread | None = None  # the thread running the work now (None: nobody)
        self._spinner: threading.Thread | None = None

    # -- from any thread ------------------------------------------------------------
    def post(self, fn: Callable[..., object], *args: Any) -> None:
        """Run ``fn(*args)`` on the executor, after what is already posted."""
        if self.where_it_lands and self._owner.acquire(False):
            outer, self.thread = self.thread, threading.current_thread()
            try:
                self._drain()
                self._run(fn, args)
                self._drain()  # what the work itself posted
            finally:
                self.thread = outer
                self._owner.release()
            if self._awaiting:
                self._wake.put(None)  # a `spin_until` looks at its condition again
            return
        self._work.append((fn, args))
        self._wake.put(None)

    def post_to_spinner(self, fn: Callable[..., object], *args: Any) -> None:
        """Run ``fn(*args)`` on the thread that spins, never where it lands: work that may block
        (a call that waits for its reply) must not hold a transport callback's thread."""
        self._spinner_work.append((fn, args))
        self._wake.put(None)

    def wake(self) -> None:
        """Make a `spin_until` look at its condition again (one that work run elsewhere met)."""
        self._wake.put(None)

    @contextmanager
    def owned(self) -> Iterator[None]:
        """Hold the executor's work on this thread for the block (nothing else runs it meanwhile):
        for a service's own thread doing its work outside a handler, as a robot's registration."""
        me = threading.current_thread()
        if self.thread is me:
            yield
            return
        with self._owner:
            self.thread = me
            try:
                yield
            finally:
                self.thread = None

    def call(self, fn: Callable[[], T], timeout: float | None = None) -> T:
        """Run ``fn()`` on the executor and return its result (inline when called from the
        thread running its work, or, holding the work, when nobody spins)."""
        if self.thread is threading.current_thread() or not self._spinning:
            with self.owned():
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
        self._wake.put(None)

    @property
    def stopped(self) -> bool:
        return self._stopped.is_set()

    # -- timers (from the work, or before it spins) --------------------------------------
    def after(self, delay: float, fn: Callable[[], object]) -> Timer:
        return self._schedule(Timer(fn, time.monotonic() + delay, None))

    def every(self, interval: float, fn: Callable[[], object]) -> Timer:
        if interval <= 0:
            raise ValueError(f"interval: must be > 0 seconds, got {interval}")
        return self._schedule(Timer(fn, time.monotonic() + interval, interval))

    def _schedule(self, timer: Timer) -> Timer:
        heapq.heappush(self._timers, (timer.due, next(self._order), timer))
        if self.where_it_lands and self._spin_thread is not threading.current_thread():
            self._wake.put(None)  # set on a callback's thread: the spinner's wait may end before it
        return timer

    # -- spinning ---------------------------------------------------------------------
    def spin_until(self, done: Callable[[], bool], timeout: float | None = None, *,
                   woken_by_work: bool = True) -> bool:
        """Run handlers and timers until ``done()`` holds (True), ``timeout`` seconds pass or the
        executor is stopped (False). May be nested in a handler, as a wait is. ``woken_by_work``
        False: work run where it lands cannot meet ``done`` without calling `wake`, so it need
        not wake this thread."""
        deadline = None if timeout is None else time.monotonic() + timeout
        outer_spinner, self._spin_thread = self._spin_thread, threading.current_thread()
        self._spinning += 1
        self._awaiting += woken_by_work
        try:
            while True:
                with self.owned():  # nested in a handler, this thread holds the work already
                    wait = self._turn(done, deadline)
                if isinstance(wait, bool):
                    return wait
                try:
                    self._wake.get(timeout=wait)
                except queue.Empty:
                    pass
        finally:
            self._spinning -= 1
            self._awaiting -= woken_by_work
            self._spin_thread = outer_spinner

    def _turn(self, done: Callable[[], bool], deadline: float | None) -> bool | float | None:
        """Run what is due and posted until nothing is: the outcome of `spin_until` (a bool), or
        how long to wait for the next posting (None: until one comes)."""
        timers, work = self._timers, self._work
        while True:
            if done():
                return True
            if self._stopped.is_set():
                return False
            now = time.monotonic()
            if timers and timers[0][0] <= now:
                self._fire(heapq.heappop(timers)[2], now)
                continue
            if work:
                fn, args = work.popleft()
                self._run(fn, args)
                continue
            if self._spinner_work and threading.current_thread() is self._spin_thread:
                fn, args = self._spinner_work.popleft()
                self._run(fn, args)
                continue
            if deadline is not None and now >= deadline:
                return done()
            wait = None if deadline is None else deadline - now
            if timers:
                to_timer = timers[0][0] - now
                wait = to_timer if wait is None else min(wait, to_timer)
            return wait

    def spin(self) -> None:
        """Run handlers and timers until `stop`."""
        self.spin_until(lambda: False, woken_by_work=False)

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
        with self.owned():
            self._drain()

    def _drain(self) -> None:
        work = self._work
        while work:
            fn, args = work.popleft()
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
