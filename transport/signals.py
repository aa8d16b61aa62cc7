"""How every process of the system is stopped (docs/commands.md, "Stopping").

SIGINT and SIGTERM end every command the same way: what it writes is finished, its Zenoh
session closed, one line says which signal stopped it, and the exit code is 128 + the
signal's number (130, 143), as a shell reports a process a signal ended. A command that runs
until stopped (a service, an observer) takes the signal as an event (`stop_on_signals`); any
other command is interrupted where it stands (`interrupt_on_signals`: an `Interrupted`, which
is a KeyboardInterrupt, so a trainer's ``except KeyboardInterrupt`` still saves its checkpoint).
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
import time
from typing import Callable, Iterator

__all__ = ["Interrupted", "stop_on_signals", "interrupt_on_signals", "received", "exit_code",
           "stopped_line", "settle", "is_stop", "held", "STOP_SIGNALS"]

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
_received: list[int] = []  # the signals this process was sent, in order


class Interrupted(KeyboardInterrupt):
    """A stop signal arrived while a command was running (not waiting for one)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def received() -> int | None:
    """The first stop signal this process was sent, if any."""
    return _received[0] if _received else None


def exit_code(signum: int) -> int:
    """A shell's code for a process a signal ended: 130 for SIGINT, 143 for SIGTERM."""
    return 128 + signum


def stopped_line(command: str, signum: int) -> str:
    return f"{command}: stopped by {signal.Signals(signum).name}"


def _note(signum: int) -> None:
    _received.append(signum)


_holding = [0]  # how deep the main thread is in `held` blocks
_held: list[int] = []  # a stop that came inside one, raised when the outermost ends
_interrupt: list[Callable[[int], None]] = []  # how `interrupt_on_signals` raises a stop


@contextlib.contextmanager
def held() -> Iterator[None]:
    """A stop that comes inside the block is raised as it ends, not within it: a process the
    block starts and records is recorded before the stop unwinds past it (else a Ctrl-C landing
    between a fork and the bookkeeping leaves that process running, nobody's to stop). Only the
    main thread is held: the handlers run there, so no other thread is ever cut by a stop, and a
    stop held for another thread's block would be raised in that thread."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _holding[0] += 1
    try:
        yield
    finally:
        _holding[0] -= 1
        if not _holding[0] and _held and _interrupt:
            signum = _held[0]
            _held.clear()
            _interrupt[0](signum)


GRACE = 20.0  # seconds an interrupted command has to unwind before it is ended regardless
_POLL = 0.1  # seconds between the watchdog's looks at the main thread
_settled = threading.Event()  # the stop reached the command's top level: nothing to deliver again


def settle() -> None:
    """The stop reached the handler that ends the command: the watchdog delivers it no more."""
    _settled.set()


def _chain(exc: BaseException | None) -> list[BaseException]:
    seen: list[BaseException] = []
    while exc is not None and not any(exc is e for e in seen):
        seen.append(exc)
        exc = exc.__cause__ or exc.__context__
    return seen


def is_stop(exc: BaseException) -> bool:
    """Whether an exception is a stop signal's unwinding: the `Interrupted` itself, one raised
    while it was being handled, or, once a signal came, one that is not an `Exception` (a Rust
    extension turns an interrupt met inside it into a panic)."""
    return any(isinstance(e, Interrupted) for e in _chain(exc)) or (bool(_received) and not isinstance(exc, Exception))


def _unwinding_in(thread_id: int) -> bool:
    """Whether that thread is handling the stop (an except, finally or ``__exit__`` on its way out)."""
    exc = sys._current_exceptions().get(thread_id)
    if isinstance(exc, tuple):  # Python 3.11: exc_info's triple
        exc = exc[1]
    return exc is not None and is_stop(exc)


def _watch(signum: int, unwinding: threading.Event, grace: float) -> None:
    """Deliver the stop again while the main thread runs on without it, and end the process after
    ``grace`` s regardless. Python drops an exception raised in a ctypes callback (numba's cache
    loader); a C extension may swallow one (numpy.random's Cython module init does, in
    ``abc.register``); either way the command would otherwise run on as if never stopped."""
    main = threading.main_thread().ident or 0
    deadline = time.monotonic() + grace
    missed = 0
    while not _settled.wait(_POLL) and time.monotonic() < deadline:
        missed = 0 if _unwinding_in(main) else missed + 1
        if missed >= 2:  # two looks apart: not the instant between a raise and its handler
            missed = 0
            unwinding.clear()
            signal.pthread_kill(main, signum)
    if not _settled.is_set():
        sys.stderr.write(f"{stopped_line('sqkf', signum)} (ended after {grace:g} s: it did not unwind)\n")
        sys.stderr.flush()
        os._exit(exit_code(signum))
    if not _settled.wait(grace):  # settled, but the exit itself hangs
        os._exit(exit_code(signum))


def interrupt_on_signals(grace: float = GRACE) -> None:
    """Either signal raises `Interrupted` in the main thread (the first thing ``sqkf`` does, so a
    process stopped while it still imports says so in one line too). Where the exception is lost
    on the way (`_watch`), the signal is delivered again, and after ``grace`` s the process ends
    regardless. The top-level handler calls `settle`."""
    unwinding = threading.Event()  # raised once: a second signal must not interrupt the clean-up
    watching: list[threading.Thread] = []  # the one watchdog, started by the first stop raised
    dropped = sys.unraisablehook

    def interrupt(signum: int) -> None:
        if not unwinding.is_set():
            unwinding.set()
            if not watching:
                watching.append(threading.Thread(target=_watch, args=(signum, unwinding, grace), name="stop-watch",
                                                 daemon=True))
                watching[0].start()
            raise Interrupted(signum)

    def handle(signum: int, _frame: object) -> None:
        _note(signum)
        if _holding[0]:
            _held.append(signum)  # raised when the `held` block ends
            return
        interrupt(signum)

    def unraisable(info: "sys.UnraisableHookArgs") -> None:
        if not isinstance(info.exc_value, Interrupted):  # a dropped stop says nothing: `_watch` delivers it again
            dropped(info)

    sys.unraisablehook = unraisable
    _interrupt[:] = [interrupt]
    for s in STOP_SIGNALS:
        signal.signal(s, handle)


def stop_on_signals(*also: Callable[[], None]) -> threading.Event:
    """An event set by SIGINT or SIGTERM, which then calls each of ``also`` (e.g. an executor's
    ``stop``), so a command finishes its file and closes its session (`received` says which)."""
    stop = threading.Event()

    def handle(signum: int, _frame: object) -> None:
        _note(signum)
        stop.set()
        for fn in also:
            fn()

    for s in STOP_SIGNALS:
        signal.signal(s, handle)
    return stop
