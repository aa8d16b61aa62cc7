"""The entry-indexed reward filter's state as arrays (`learning.learners.entry_filter`): one
layout that the compiled kernels (`learning.compiled.entry_filter`) and the plain ones
(`learning.learners.plain`) both work on, so a filter moves between the two unchanged."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from learning.learners.pages import sparse_zeros

__all__ = ["EntryFilterArrays", "new_entry_filter", "ES_FIELDS", "FIRST_CAP", "packed_size", "reserved_pool",
           "MAX_RESERVED"]

ES_FIELDS = ("t", "mu0", "var0", "min_var", "change_var", "mu", "var", "used",
             "prev_g", "prev_state", "prev_slot", "prev_var", "cut", "packed", "held")
(_T, _MU0, _VAR0, _MINVAR, _CHANGE, _MU, _VAR, _USED, _PREVG, _PREVS, _PREVK, _PREVV, _CUT,
 _PACKED, _HELD) = range(len(ES_FIELDS))
FIRST_CAP = 8
# The most pool values reserved at the start: 2²⁶, 256 MiB of address space as float32 (the third
# of three robots, 120 entries a state over 8,192 states, would take 89 M). Past two thirds of it
# the pool grows by copying, as it did before the reservation; no run of ours has come near.
MAX_RESERVED = 1 << 26


def packed_size(rows: int) -> int:
    """Values of a packed lower triangle of ``rows`` rows."""
    return rows * (rows + 1) // 2


def reserved_pool(n_states: int, width: int) -> int:
    """Pool values for every block at its full size and the half again that blocks left behind
    may take before they are compacted away in place (`ef_grown`): zeros the system commits page
    by page as blocks fill, so the pool is never grown by copying (which held the old and the new
    pool at once, and at five robots stepped the peak RSS up by 20-25 MiB each time)."""
    full, room = n_states * packed_size(width), packed_size(width)
    return min(full + full // 2 + 2 * room, MAX_RESERVED)


class EntryFilterArrays(NamedTuple):
    """One robot's filter. Block of state s: the lower triangle of a ``block_cap[s]``-row
    covariance, packed row by row (row a from a(a+1)/2) in ``pool`` from ``block_at[s]``
    (−1: never visited), its first ``block_len[s]`` rows in use. (Filters saved before the
    blocks were packed held square ones, ``block_cap[s]``² values; ``sc`` then lacks
    ``packed``, and `ef_from_arrays` packs them.)"""

    slot_of: np.ndarray    # int32[|S|, width]: entry → slot in its state's block, −1 if never seen
    slot_code: np.ndarray  # int32[|S|, width]: slot → entry code
    r_hat: np.ndarray      # float64[|S|, width]: r̂ per entry (prior mean 0)
    block_at: np.ndarray   # int64[|S|]
    block_cap: np.ndarray  # int32[|S|]
    block_len: np.ndarray  # int32[|S|]
    pool: np.ndarray       # float64 or float32 [pool size]: the covariance blocks; sc[held] of it is theirs
    history: np.ndarray    # float64[window]: ring of the latest b̂
    counted: np.ndarray    # float64[window]: 1 where the increment into that b̂ is a sample of z
    sc: np.ndarray         # float64 scalars, see ES_FIELDS


def new_entry_filter(n_states: int, width: int, mu0: float, var0: float, window: int, min_var: float,
                     change_var: float = 0.0, pool: int | None = None, cut: bool = False,
                     dtype: str = "float64") -> EntryFilterArrays:
    """A fresh filter over ``n_states`` × ``width`` entries, its covariance blocks held as ``dtype``
    in a pool of ``pool`` values (None: `reserved_pool`)."""
    if pool is None:
        pool = reserved_pool(n_states, width)
    sc = np.zeros(len(ES_FIELDS))
    sc[_MU0], sc[_VAR0], sc[_MINVAR], sc[_CHANGE] = mu0, var0, min_var, change_var
    sc[_CUT] = 1.0 if cut else 0.0
    sc[_PACKED] = 1.0
    sc[_MU], sc[_VAR] = mu0, max(var0, min_var)
    sc[_PREVS] = sc[_PREVK] = -1
    return EntryFilterArrays(np.full((n_states, width), -1, dtype=np.int32), sparse_zeros((n_states, width), np.int32),
                             sparse_zeros((n_states, width)), np.full(n_states, -1, dtype=np.int64),
                             np.zeros(n_states, np.int32), np.zeros(n_states, np.int32),
                             np.zeros(max(pool, packed_size(width)), dtype=dtype), np.zeros(window), np.ones(window), sc)
