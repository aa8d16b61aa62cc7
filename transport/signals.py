"""How every process of the system is stopped (docs/commands.md, "Stopping").

SIGINT and SIGTERM end every command the same way: what it writes is finished, its Zenoh
session closed, one line says which signal stopped it, and the exit code is 128 + the
signal's number (130, 143), as a shell reports a process a signal ended. A command that runs
until stopped (a service, an observer) takes the signal as an event (`stop_on_signals`); any
other command is interrupted where it stands (`interrupt_on_signals`: an `Interrupted`, which
is a KeyboardInterrupt, so a trainer's ``except KeyboardInterrupt`` still saves its checkpoint).
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from typing import Callable

__all__ = ["Interrupted", "stop_on_signals", "interrupt_on_signals", "received", "exit_code",
           "stopped_line", "STOP_SIGNALS"]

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


GRACE = 20.0  # seconds an interrupted command has to unwind before it is ended regardless


def _end_after_grace(signum: int, grace: float) -> None:
    """An exception raised where Python cannot pass it on (in a ctypes callback, such as numba's
    cache loader) is printed and dropped, and the command would run on: end it after ``grace`` s."""

    def end() -> None:
        time.sleep(grace)
        sys.stderr.write(f"{stopped_line('sqkf', signum)} (ended after {grace:g} s: it did not unwind)\n")
        sys.stderr.flush()
        os._exit(exit_code(signum))

    threading.Thread(target=end, name="stop-grace", daemon=True).start()


def interrupt_on_signals(grace: float = GRACE) -> None:
    """Either signal raises `Interrupted` in the main thread (the first thing ``sqkf`` does, so a
    process stopped while it still imports says so in one line too). Where Python drops the
    exception (a ctypes callback), the signal is sent again a moment later, and after ``grace``
    s the process ends regardless."""
    unwinding = threading.Event()  # raised once: a second signal must not interrupt the clean-up
    dropped = sys.unraisablehook

    def handle(signum: int, _frame: object) -> None:
        _note(signum)
        if not unwinding.is_set():
            unwinding.set()
            if len(_received) == 1:
                _end_after_grace(signum, grace)
            raise Interrupted(signum)

    def again(signum: int) -> None:
        time.sleep(0.05)
        unwinding.clear()
        signal.pthread_kill(threading.main_thread().ident or 0, signum)

    def unraisable(info: "sys.UnraisableHookArgs") -> None:
        if isinstance(info.exc_value, Interrupted):  # said nothing, passed on nothing: deliver it again
            threading.Thread(target=again, args=(info.exc_value.signum,), name="stop-again", daemon=True).start()
            return
        dropped(info)

    sys.unraisablehook = unraisable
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
