"""A signal that lands while Python code runs inside a ctypes callback, where an exception is
dropped (as numba's cache loader runs): the stop must still come, in one line."""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading
import time

from transport.signals import Interrupted, exit_code, interrupt_on_signals, stopped_line

interrupt_on_signals(grace=10.0)


def inside() -> None:
    threading.Timer(0.1, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
    end = time.monotonic() + 0.5
    while time.monotonic() < end:  # Python bytecode, so the handler runs here, and its exception is dropped
        pass


try:
    ctypes.CFUNCTYPE(None)(inside)()
    print("callback done", flush=True)
    while True:
        time.sleep(0.01)
except Interrupted as stop:
    print(stopped_line("dropped", stop.signum), file=sys.stderr, flush=True)
    sys.exit(exit_code(stop.signum))
