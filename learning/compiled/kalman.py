"""The state-indexed reward filter's step (`learning.learners.kalman` has the model), compiled."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kernels.jit import compile_together
from learning.compiled.noise import noise_parameters
from learning.learners import plain as _plain
from learning.learners.filter_arrays import (_KP, _NN, MAX_PENDING, FilterArrays)

__all__ = ["kf_needs_room", "kf_flush", "kf_step", "kf_run"]


@njit(cache=True)
def kf_flush(f: FilterArrays) -> None:
    """Fold the pending downdates into Σ0: Σ0 −= Σ_l w_l w_lᵀ, the terms summed in order of l (as
    the plain kernel sums them; a BLAS product would round differently on each side)."""
    kp = int(f.sc[_KP])
    if kp == 0:
        return
    nn = int(f.sc[_NN])
    prod = np.zeros((nn, nn))
    for l in range(kp):
        wl = f.pending[l]
        for a in range(nn):
            c = wl[a]
            row = prod[a]
            for b in range(nn):
                row[b] += c * wl[b]
    sigma = f.sigma
    for a in range(nn):
        row = sigma[a]
        prow = prod[a]
        for b in range(nn):
            row[b] -= prow[b]
    f.sc[_KP] = 0


@njit(cache=True)
def _measure(f: FilterArrays, nn: int, i: int, j: int, y: float, noise: float) -> None:
    """Scalar update for y = r(i) − r(j) + v (j < 0: y = r(i) + v), Var v = noise."""
    sigma, pending, r_hat = f.sigma, f.pending, f.r_hat
    kp = int(f.sc[_KP])
    u = pending[kp, :nn]  # Σd is computed in place, then scaled into w_kp
    if j >= 0:
        for m in range(nn):
            u[m] = sigma[i, m] - sigma[j, m]
    else:
        for m in range(nn):
            u[m] = sigma[i, m]
    for l in range(kp):
        wl = pending[l]
        c = wl[i] - wl[j] if j >= 0 else wl[i]
        if c != 0.0:
            for m in range(nn):
                u[m] -= c * wl[m]
    if j >= 0:
        s = u[i] - u[j] + noise
        innov = y - (r_hat[i] - r_hat[j])
    else:
        s = u[i] + noise
        innov = y - r_hat[i]
    gain = innov / s
    scale = 1.0 / math.sqrt(s)
    for m in range(nn):
        r_hat[m] += u[m] * gain
        u[m] *= scale
    kp += 1
    f.sc[_KP] = kp
    limit = min(MAX_PENDING, max(8, int(math.sqrt(6.0 * nn))))
    if kp >= limit:
        kf_flush(f)


# the step has one source, the plain one; the downdate and its flush above are its loop twins
kf_needs_room, kf_step = compile_together(_plain, "kf_needs_room", "kf_step",
                                          using={"_kf_measure": _measure, "noise_parameters": noise_parameters})


@njit(cache=True)
def kf_run(f: FilterArrays, states: np.ndarray, rewards: np.ndarray, start: int, out: np.ndarray) -> int:
    """Filter a recorded stream from index ``start``; returns where it stopped (len = done,
    less = the filter needs `grown` first). Used by replay tools and the benchmark."""
    for t in range(start, states.shape[0]):
        r = kf_step(f, states[t], rewards[t])
        if math.isnan(r):
            return t
        out[t] = r
    return states.shape[0]
