"""The entry-indexed reward filter's step (`learning.learners.entry_filter` has the model), compiled:
the step from the plain kernels' source, with the rank-1 update as loops."""

from __future__ import annotations

import numpy as np
from numba import njit

from kernels.jit import compile_together
from learning.compiled.noise import noise_parameters
from learning.learners import plain as _plain
from learning.learners.entry_filter_arrays import EntryFilterArrays

__all__ = ["ef_needs_room", "ef_step"]


@njit(cache=True)
def _cov(pool: np.ndarray, at: int, a: int, b: int) -> float:
    """Σ[a, b] of the block packed from ``at`` (its lower triangle, row by row)."""
    return pool[at + a * (a + 1) // 2 + b] if a >= b else pool[at + b * (b + 1) // 2 + a]


@njit(cache=True)
def _measure(f: EntryFilterArrays, s: int, i: int, j: int, y: float, noise: float) -> None:
    """Scalar update of state s's block for y = r(i) − r(j) + v (j < 0: y = r(i) + v), Var v = noise."""
    pool, at, n = f.pool, f.block_at[s], f.block_len[s]
    u = np.empty(n)
    for m in range(n):
        u[m] = _cov(pool, at, m, i) - (_cov(pool, at, m, j) if j >= 0 else 0.0)
    if j >= 0:
        var = u[i] - u[j] + noise
        innov = y - (f.r_hat[s, f.slot_code[s, i]] - f.r_hat[s, f.slot_code[s, j]])
    else:
        var = u[i] + noise
        innov = y - f.r_hat[s, f.slot_code[s, i]]
    gain = innov / var
    inv = 1.0 / var
    for a in range(n):
        f.r_hat[s, f.slot_code[s, a]] += u[a] * gain
        ua = u[a] * inv
        row = pool[at + a * (a + 1) // 2: at + a * (a + 1) // 2 + a + 1]
        for b in range(a + 1):  # the row view lets the loop vectorise
            row[b] -= ua * u[b]


# the step and its bookkeeping have one source, the plain one; the rank-1 update above is its loop twin
ef_needs_room, _slot, ef_step = compile_together(_plain, "ef_needs_room", "_ef_slot", "ef_step",
                                                 using={"_ef_measure": _measure, "noise_parameters": noise_parameters})
