"""The learners' reserved zeros (thesis §4.2.2's filters and eq 4.1's tables, a row per world
state made up front): a row written takes its own pages, not a huge page around it, so memory
follows the states visited (issue #32 item 4, five robots in bounded memory)."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from learning.learners.pages import sparse_zeros

_MIB = 1 << 20


def _held(a: np.ndarray) -> dict[str, int]:
    """The kB figures, summed, of this process's mappings that overlap ``a``'s memory (/proc/self/smaps)."""
    lo, hi = a.ctypes.data, a.ctypes.data + a.nbytes
    figures: dict[str, int] = {}
    inside = False
    with open("/proc/self/smaps") as fh:
        for line in fh:
            head = line.split()
            if not head[0].endswith(":"):  # a mapping's first line: its address range
                start, end = (int(x, 16) for x in head[0].split("-"))
                inside = start < hi and lo < end
            elif inside and len(head) >= 2 and head[1].isdigit():
                figures[head[0][:-1]] = figures.get(head[0][:-1], 0) + int(head[1])
    return figures


@pytest.mark.parametrize("shape, dtype", [((4096, 720), np.float32), ((3, 5), np.int16), (2 ** 20, np.int32)])
def test_is_zeros_of_the_shape_and_dtype_asked_and_writable(shape, dtype):
    """A reserved table reads as np.zeros would, small or large, and takes writes."""
    a = sparse_zeros(shape, dtype)
    assert a.shape == (shape if isinstance(shape, tuple) else (shape,)) and a.dtype == np.dtype(dtype)
    assert not a.any()
    a.flat[-1] = 7
    assert a.flat[-1] == 7 and a.flags.c_contiguous


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads the mapping's pages from /proc")
def test_a_row_written_in_a_large_table_takes_only_its_own_pages():
    """One element written in every 2 MiB stretch of a 64 MiB table: each write makes resident one
    base page (4 KiB), so the table holds well under 1 MiB, where huge pages would hold all 64."""
    a = sparse_zeros((16_384, 1024), np.float32)
    step = 2 * _MIB // a.itemsize
    a.reshape(-1)[::step] = 1.0
    held = _held(a)
    assert held["AnonHugePages"] == 0
    assert held["Rss"] * 1024 < _MIB
