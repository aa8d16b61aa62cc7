"""A stop signal whose exception is lost on the way, then the command runs on: the stop must
still come, in one line, well before the grace period ends it regardless.

``callback``: the signal lands while Python code runs inside a ctypes callback, where Python
drops the exception (as numba's cache loader runs). ``swallowed``: the code it lands in catches
everything and goes on, as a C extension's module init does (numpy.random's, in ``abc.register``).
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading
import time

from transport.signals import exit_code, interrupt_on_signals, is_stop, received, settle, stopped_line

interrupt_on_signals(grace=10.0)


def signalled_soon() -> None:
    threading.Timer(0.1, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
    end = time.monotonic() + 0.5
    while time.monotonic() < end:  # Python bytecode, so the handler runs here
        pass


def swallowed() -> None:
    try:
        signalled_soon()
    except BaseException:  # noqa: BLE001 - the library that loses the stop
        pass


try:
    if sys.argv[1] == "callback":
        ctypes.CFUNCTYPE(None)(signalled_soon)()
    else:
        swallowed()
    print("lost", flush=True)
    while True:
        time.sleep(0.01)
except BaseException as exc:
    if not is_stop(exc):
        raise
    settle()
    print(stopped_line(sys.argv[1], received() or 0), file=sys.stderr, flush=True)
    sys.exit(exit_code(received() or 0))
