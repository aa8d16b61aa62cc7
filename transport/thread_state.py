"""A Python thread state kept for each of Zenoh's threads that runs our callbacks
(docs/architecture.md §6, "A callback keeps its thread state").

zenoh-python enters Python from its Rust threads through pyo3, which brackets each call with
``PyGILState_Ensure`` and ``PyGILState_Release``. On a thread Python did not create, the
release that ends the outermost ensure deletes the thread state that ensure made, so every
callback built a thread state and its frame stack afresh: an ``mmap`` and a ``munmap`` per
message, seen in a robot's system calls once per step, and about 10 µs of CPU per message
in `benchmarks/bench_thread_state.py`. CPython documents the remedy (gh-146219, and PyO3
issue 2495 for pyo3's side): keep one outer ``PyGILState_Ensure`` outstanding for the
thread's life, so the nested pairs never bring the state's count back to zero.

Zenoh's runtimes keep their worker threads for the life of the process, so a state kept per
thread is a few kilobytes each, freed when the interpreter finalizes. A thread that ends
leaves its state behind; should callbacks ever come on ever new threads, keeping stops at
`MOST_KEPT` threads and the rest go on as before.
"""

from __future__ import annotations

import ctypes
import threading
from typing import Callable, TypeVar

__all__ = ["kept_on_its_thread", "MOST_KEPT"]

MOST_KEPT = 64  # threads whose state is kept; beyond, a callback makes and drops its own as before

_ensure = ctypes.pythonapi.PyGILState_Ensure
_ensure.argtypes, _ensure.restype = [], ctypes.c_int
_kept: set[int] = set()  # idents of the threads whose state is kept
_lock = threading.Lock()

A = TypeVar("A")


def _keep_this_thread() -> None:
    """Take one ``PyGILState_Ensure`` this thread never releases (it holds the GIL: the call only counts)."""
    with _lock:
        ident = threading.get_ident()
        if ident in _kept or len(_kept) >= MOST_KEPT:
            return
        _kept.add(ident)
        _ensure()


def kept_on_its_thread(fn: Callable[[A], None]) -> Callable[[A], None]:
    """``fn`` as a callback Zenoh runs on its own thread, whose Python state then lasts from one call to the next."""
    get_ident, kept = threading.get_ident, _kept

    def callback(arg: A) -> None:
        if get_ident() not in kept:
            _keep_this_thread()
        fn(arg)

    return callback
