"""Zeros that take memory page by page as they are first written, in the system's base pages.

The filters and tables keep a row for every world state, made up front, and count on a page never
written costing nothing. numpy asks for transparent huge pages on its large arrays (and a kernel
set to use them always does so unasked), and then the first write into a 2 MiB stretch takes all
of it: a row of a few KiB written holds 2 MiB. Five robots' training held about 60 MiB more at 500
rounds that way (docs/benchmarks.md). Only the arrays indexed by state take these: the filters'
pools, filled from the front, keep numpy's huge pages, which walk a row's chunks about a fifth
faster."""

from __future__ import annotations

import math
import mmap

import numpy as np

__all__ = ["sparse_zeros"]

_HUGE_PAGE = 1 << 21  # a smaller array cannot take a huge page of its own


def sparse_zeros(shape: int | tuple[int, ...], dtype: np.dtype | type | str = np.float64) -> np.ndarray:
    """``np.zeros(shape, dtype)``, held in a private anonymous mapping that refuses huge pages."""
    dt = np.dtype(dtype)
    dims = (shape,) if isinstance(shape, int) else tuple(shape)
    count = math.prod(dims)
    if count * dt.itemsize < _HUGE_PAGE or not hasattr(mmap, "MAP_PRIVATE"):
        return np.zeros(dims, dt)
    buf = mmap.mmap(-1, count * dt.itemsize, flags=mmap.MAP_PRIVATE | mmap.MAP_ANONYMOUS,
                    prot=mmap.PROT_READ | mmap.PROT_WRITE)
    if hasattr(mmap, "MADV_NOHUGEPAGE"):
        buf.madvise(mmap.MADV_NOHUGEPAGE)
    return np.frombuffer(buf, dtype=dt, count=count).reshape(dims)
