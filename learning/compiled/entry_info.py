"""The entry-indexed reward filter's step in information form (`learning.learners.entry_info` has
the model), compiled: the step from the plain kernels' source, with the solver as loops."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kernels.jit import compile_together
from learning.compiled.noise import noise_parameters
from learning.learners import plain as _plain
from learning.learners.entry_info_arrays import _ITERS, _SOLVES, _TOL, _UNCONVERGED, CHUNK, EntryInfoArrays

__all__ = ["ei_needs_room", "ei_step"]


@njit(cache=True)
def _adjacency(f: EntryInfoArrays, row: int, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The row's edges by slot (CSR): slot u's neighbours ``other[at[u]:at[u + 1]]`` with their
    weights, in list order, so each slot's products add up in the order `plain._ei_edges` gives them."""
    at = np.zeros(n + 1, np.int64)
    c, left = f.first[row], f.n_edges[row]
    while c > 0:
        count = CHUNK if left > CHUNK else left
        for e in range(count):
            code = f.pair[c, e]
            at[(code >> 16) + 1] += 1
            at[(code & 0xFFFF) + 1] += 1
        left -= count
        c = f.next_chunk[c]
    for u in range(n):
        at[u + 1] += at[u]
    fill = at[:n].copy()
    other, weight = np.empty(at[n], np.int64), np.empty(at[n])
    c, left = f.first[row], f.n_edges[row]
    while c > 0:
        count = CHUNK if left > CHUNK else left
        for e in range(count):
            code = f.pair[c, e]
            a, b, w = code >> 16, code & 0xFFFF, np.float64(f.weight[c, e])
            other[fill[a]], weight[fill[a]] = b, w
            fill[a] += 1
            other[fill[b]], weight[fill[b]] = a, w
            fill[b] += 1
        left -= count
        c = f.next_chunk[c]
    return at, other, weight


@njit(cache=True)
def _solve(f: EntryInfoArrays, row: int) -> None:
    """`plain._ei_solve` as loops over the row's adjacency, each value computed in the same order."""
    n = f.n_slots[row]
    x, eta = f.x[row], f.eta[row]
    r, z, p, q, d = f.work[0], f.work[1], f.work[2], f.work[3], f.work[4]
    for u in range(n):
        d[u] = 1.0 + f.degree[row, u]
    at, other, weight = _adjacency(f, row, n)
    for u in range(n):
        acc = 0.0
        for e in range(at[u], at[u + 1]):
            acc += weight[e] * x[other[e]]
        r[u] = (eta[u] - d[u] * x[u]) + acc
    bn = 0.0
    for u in range(n):
        bn += eta[u] * eta[u]
    limit = f.sc[_TOL] * math.sqrt(bn)
    rz, rn = 0.0, 0.0
    for u in range(n):
        z[u] = r[u] / d[u]
        p[u] = z[u]
        rz += r[u] * z[u]
        rn += r[u] * r[u]
    it, most = 0, 4 * n + 50
    while math.sqrt(rn) > limit and it < most:
        pq = 0.0
        for u in range(n):
            acc = 0.0
            for e in range(at[u], at[u + 1]):
                acc += weight[e] * p[other[e]]
            q[u] = d[u] * p[u] - acc
            pq += p[u] * q[u]
        if pq <= 0.0:
            break
        alpha = rz / pq
        rn, rz2 = 0.0, 0.0
        for u in range(n):
            x[u] += alpha * p[u]
            r[u] -= alpha * q[u]
            rn += r[u] * r[u]
            z[u] = r[u] / d[u]
            rz2 += r[u] * z[u]
        beta = rz2 / rz
        rz = rz2
        for u in range(n):
            p[u] = z[u] + beta * p[u]
        it += 1
    f.sc[_SOLVES] += 1
    f.sc[_ITERS] += it
    if math.sqrt(rn) > limit:
        f.sc[_UNCONVERGED] += 1


# the step and its bookkeeping have one source, the plain one; the solver above is its loop twin
ei_needs_room, _row, _slot, _add_edge, ei_step = compile_together(
    _plain, "ei_needs_room", "_ei_row", "_ei_slot", "_ei_add_edge", "ei_step",
    using={"_ei_solve": _solve, "noise_parameters": noise_parameters})
