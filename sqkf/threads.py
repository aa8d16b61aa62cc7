"""Keep BLAS single-threaded: the reward filter's matrix products are small and the
trainer runs one worker per core, so BLAS threads only add contention. Import this
before numpy (it imports nothing heavy itself)."""

from __future__ import annotations

import os

from kernels.loading import BLAS_THREADS

__all__ = ["single_thread_blas"]


def single_thread_blas() -> None:
    for var, value in BLAS_THREADS.items():
        os.environ.setdefault(var, value)
