"""Keep BLAS single-threaded: the reward filter's matrix products are small and the
trainer runs one worker per core, so BLAS threads only add contention. Import this
before numpy (it imports nothing heavy itself)."""

from __future__ import annotations

import os

__all__ = ["single_thread_blas"]


def single_thread_blas() -> None:
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
