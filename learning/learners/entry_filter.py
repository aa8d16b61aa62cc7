"""The reward filter indexed by a robot's own Q entry (s, a¹..aⁱ), block-diagonal by world state.

Thesis §4.2.2 filters x = (r(1..N), b) with g_t = r(i_t) + b_t, A = I, noise on b only
(mean μ, variance σ²), Σ2 = 0, x0 = 0, P0 = I. With i_t the *world state*, every action in
a state gets the same r̂ and the filter cannot credit an action (docs/architecture.md §8, "which index").
Here i_t is the entry robot i updates in eq 4.2: e_t = (s_t, a¹..aⁱ), one of
N = |S|·m!/(m−i)! entries. One change to the model keeps it tractable:

* when the world state changes (s_t ≠ s_{t−1}), b forgets its correlation with the
  previous state's entries (P[b, r] ← 0). With ``cut`` it forgets everything (b is
  unknown, the limit P[b, b] → ∞): each state's estimates then compare only the pushes
  tried in it, and since b's jump at a change is then no sample of z, the §4.2.2.3
  estimate of μ and σ² uses only the increments within a state. Otherwise b keeps its
  mean and variance, plus ``change_var``.

Then the posterior is block-diagonal by world state (cross-state covariances start at 0
and no update ever touches two states' entries), so each visited state keeps a k × k
block over its k visited entries (k ≤ m!/(m−i)!, 120 for the third of three robots).
As in `kalman.py`, the exact observation pins b = g − r(e) after every step, so b is
eliminated:

* first step, or the first after a state change: g_t = r(e_t) + b with b independent of
  the block, mean b̂_{t−1} + μ and variance P[e_{t−1}, e_{t−1}] + σ² (+ change_var); with
  ``cut`` a first step after a change tells nothing about r and only pins b;
* same state, new entry: g_t − g_{t−1} − μ = r(e_t) − r(e_{t−1}) + noise of variance σ²;
* same entry: no information on r, b is re-pinned.

A step costs at most one rank-1 update of one block's lower triangle (k(k+1) flops); memory grows with
the entries visited. μ and σ² are re-estimated from the b̂ history as in §4.2.2.3. The
tests check every value against a dense filterpy filter of this same model.
"""

from __future__ import annotations

import math

import numpy as np

from learning.learners.entry_filter_arrays import _MU, _T, _USED, _VAR, EntryFilterArrays, new_entry_filter
from learning.learners.kernels import load_kernels
from learning.learners.noise import NoiseEstimate, check_noise_settings

__all__ = ["EntryFilter", "EntryFilterArrays", "new_entry_filter", "ef_grown", "ef_to_arrays", "ef_from_arrays",
           "ef_nbytes"]


def ef_grown(f: EntryFilterArrays) -> EntryFilterArrays:
    """The same filter with twice the pool."""
    pool = np.zeros(2 * f.pool.shape[0])
    pool[: f.pool.shape[0]] = f.pool
    return f._replace(pool=pool)


class EntryFilter(NoiseEstimate):
    """One robot's entry-indexed reward filter with the thesis's defaults (σ² = 0.1, μ = 0, n = 201)."""

    T, MU, VAR = _T, _MU, _VAR

    def __init__(self, n_states: int, width: int, *, mu0: float = 0.0, var0: float = 0.1, window: int = 201,
                 min_var: float = 1e-9, change_var: float = 0.0, pool: int = 1 << 16, cut: bool = False,
                 kernels: str = "compiled") -> None:
        """``kernels``: the compiled arithmetic, or the ``plain`` one a robot process runs."""
        if n_states <= 0 or width <= 0:
            raise ValueError(f"n_states, width: must be > 0, got {n_states}, {width}")
        check_noise_settings(window, var0, min_var)
        if change_var < 0:
            raise ValueError(f"change_var: must be >= 0, got {change_var}")
        self.f = new_entry_filter(n_states, width, mu0, var0, window, min_var, change_var, pool, cut)
        self.ops = load_kernels(kernels)

    @property
    def n_states(self) -> int:
        return int(self.f.slot_of.shape[0])

    @property
    def width(self) -> int:
        return int(self.f.slot_of.shape[1])

    @property
    def n_visited(self) -> int:
        return int(self.f.block_len.sum())

    @property
    def nbytes(self) -> int:
        return ef_nbytes(self.f)

    def update(self, state: int, code: int, g: float) -> float:
        """Filter the global reward of a step taken in entry (state, code)."""
        if not 0 <= state < self.n_states:
            raise ValueError(f"state: {state} outside 0..{self.n_states - 1}")
        if not 0 <= code < self.width:
            raise ValueError(f"code: {code} outside 0..{self.width - 1}")
        if not math.isfinite(g):
            raise ValueError(f"g: the global reward must be finite, got {g}")
        ops = self.ops
        while ops.ef_needs_room(self.f):
            self.f = ef_grown(self.f)
        return float(ops.ef_step(self.f, int(state), int(code), float(g)))

    def estimate(self, state: int, code: int) -> float:
        return float(self.f.r_hat[state, code])

    def covariance(self, state: int) -> tuple[np.ndarray, np.ndarray]:
        """(entry codes, posterior covariance) of the entries of ``state`` seen so far."""
        f = self.f
        n, cap, at = int(f.block_len[state]), int(f.block_cap[state]), int(f.block_at[state])
        if n == 0:
            return np.zeros(0, dtype=np.int32), np.zeros((0, 0))
        low = np.tril(f.pool[at: at + cap * cap].reshape(cap, cap)[:n, :n])
        return f.slot_code[state, :n].copy(), low + np.tril(low, -1).T

    def saved(self) -> dict[str, np.ndarray]:
        """The filter as a learner saves it beside its tables (``kf_<name>``)."""
        return {f"kf_{k}": v for k, v in ef_to_arrays(self.f).items()}

    def restore_saved(self, arrays: dict[str, np.ndarray]) -> None:
        """Load the ``kf_*`` arrays of a saved learner; ValueError naming what does not fit."""
        kf = {k[3:]: v for k, v in arrays.items() if k.startswith("kf_")}
        self.f = ef_from_arrays(kf, self.f)


def ef_nbytes(f: EntryFilterArrays) -> int:
    """Bytes a filter holds, counting the pool as far as it is used."""
    return sum(a.nbytes for a in f) - f.pool.nbytes + int(f.sc[_USED]) * 8


def ef_to_arrays(f: EntryFilterArrays) -> dict[str, np.ndarray]:
    """Named copies of the filter's arrays, the pool trimmed to what is used."""
    return {k: (v[: int(f.sc[_USED])] if k == "pool" else v).copy() for k, v in f._asdict().items()}


def ef_from_arrays(arrays: dict[str, np.ndarray], like: EntryFilterArrays) -> EntryFilterArrays:
    """Inverse of `ef_to_arrays` for a filter shaped like ``like``; ValueError naming the array
    that is missing or does not fit (``kf_<name>``)."""
    got = {}
    for name, cur in like._asdict().items():
        if name not in arrays:
            raise ValueError(f"kf_{name}: missing from the saved learner (not an entry-indexed filter?)")
        arr = np.asarray(arrays[name])
        if name != "pool" and arr.shape != cur.shape:
            raise ValueError(f"kf_{name}: saved shape {arr.shape} does not match configured {cur.shape}")
        got[name] = arr.astype(cur.dtype).copy()
    used = int(got["sc"][_USED])
    ends = got["block_at"] + got["block_cap"].astype(np.int64) ** 2
    if used > got["pool"].shape[0] or ends.max(initial=0) > used:
        raise ValueError(f"kf_pool: {got['pool'].shape[0]} values, shorter than its blocks need")
    width = like.slot_of.shape[1]
    pool = np.zeros(max(used + width * width, like.pool.shape[0]))
    pool[:used] = got["pool"][:used]
    got["pool"] = pool
    return EntryFilterArrays(**got)
