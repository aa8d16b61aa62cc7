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
from typing import NamedTuple

import numpy as np
from numba import njit

from learning.learners.noise import NoiseEstimate, check_noise_settings, noise_parameters

__all__ = ["EntryFilter", "EntryFilterArrays", "new_entry_filter", "ef_step", "ef_needs_room", "ef_grown",
           "ef_to_arrays", "ef_from_arrays", "ef_nbytes", "ES_FIELDS"]

ES_FIELDS = ("t", "mu0", "var0", "min_var", "change_var", "mu", "var", "used",
             "prev_g", "prev_state", "prev_slot", "prev_var", "cut")
(_T, _MU0, _VAR0, _MINVAR, _CHANGE, _MU, _VAR, _USED, _PREVG, _PREVS, _PREVK, _PREVV, _CUT) = range(len(ES_FIELDS))
FIRST_CAP = 8


class EntryFilterArrays(NamedTuple):
    """One robot's filter. Block of state s: ``block_cap[s]``² doubles of ``pool`` from
    ``block_at[s]`` (−1: never visited), its first ``block_len[s]`` slots in use."""

    slot_of: np.ndarray    # int32[|S|, width]: entry → slot in its state's block, −1 if never seen
    slot_code: np.ndarray  # int32[|S|, width]: slot → entry code
    r_hat: np.ndarray      # float64[|S|, width]: r̂ per entry (prior mean 0)
    block_at: np.ndarray   # int64[|S|]
    block_cap: np.ndarray  # int32[|S|]
    block_len: np.ndarray  # int32[|S|]
    pool: np.ndarray       # float64[pool size]: the covariance blocks, row-major
    history: np.ndarray    # float64[window]: ring of the latest b̂
    counted: np.ndarray    # float64[window]: 1 where the increment into that b̂ is a sample of z
    sc: np.ndarray         # float64 scalars, see ES_FIELDS


def new_entry_filter(n_states: int, width: int, mu0: float, var0: float, window: int, min_var: float,
                     change_var: float = 0.0, pool: int = 1 << 16, cut: bool = False) -> EntryFilterArrays:
    """A fresh filter over ``n_states`` × ``width`` entries."""
    sc = np.zeros(len(ES_FIELDS))
    sc[_MU0], sc[_VAR0], sc[_MINVAR], sc[_CHANGE] = mu0, var0, min_var, change_var
    sc[_CUT] = 1.0 if cut else 0.0
    sc[_MU], sc[_VAR] = mu0, max(var0, min_var)
    sc[_PREVS] = sc[_PREVK] = -1
    return EntryFilterArrays(np.full((n_states, width), -1, dtype=np.int32), np.zeros((n_states, width), np.int32),
                             np.zeros((n_states, width)), np.full(n_states, -1, dtype=np.int64),
                             np.zeros(n_states, np.int32), np.zeros(n_states, np.int32),
                             np.zeros(max(pool, width * width)), np.zeros(window), np.ones(window), sc)


@njit(cache=True)
def ef_needs_room(f: EntryFilterArrays) -> bool:
    """Could the next step need more pool than is left? (The caller then calls `ef_grown`.)"""
    width = f.slot_of.shape[1]
    return int(f.sc[_USED]) + width * width > f.pool.shape[0]


def ef_grown(f: EntryFilterArrays) -> EntryFilterArrays:
    """The same filter with twice the pool."""
    pool = np.zeros(2 * f.pool.shape[0])
    pool[: f.pool.shape[0]] = f.pool
    return f._replace(pool=pool)


@njit(cache=True)
def _slot(f: EntryFilterArrays, s: int, code: int) -> int:
    """The entry's slot in state s's block, made (prior mean 0, variance 1) if new."""
    k = f.slot_of[s, code]
    if k >= 0:
        return k
    width = f.slot_of.shape[1]
    cap = f.block_cap[s]
    n = f.block_len[s]
    if f.block_at[s] < 0 or n == cap:  # a first block, or one twice the size; the old one is left behind
        new_cap = min(width, FIRST_CAP) if cap == 0 else min(width, 2 * cap)
        at = int(f.sc[_USED])
        f.pool[at: at + new_cap * new_cap] = 0.0
        old = f.block_at[s]
        for a in range(n):
            for b in range(a + 1):
                f.pool[at + a * new_cap + b] = f.pool[old + a * cap + b]
        f.block_at[s] = at
        f.block_cap[s] = new_cap
        f.sc[_USED] = at + new_cap * new_cap
        cap = new_cap
    at = f.block_at[s]
    f.pool[at + n * cap + n] = 1.0
    f.slot_of[s, code] = n
    f.slot_code[s, n] = code
    f.r_hat[s, code] = 0.0
    f.block_len[s] = n + 1
    return n


@njit(cache=True)
def _block(f: EntryFilterArrays, s: int) -> np.ndarray:
    """State s's covariance block as a cap × cap view; only its lower triangle is kept."""
    at, cap = f.block_at[s], f.block_cap[s]
    return f.pool[at: at + cap * cap].reshape((cap, cap))


@njit(cache=True)
def _cov(blk: np.ndarray, a: int, b: int) -> float:
    return blk[a, b] if a >= b else blk[b, a]


@njit(cache=True)
def _measure(f: EntryFilterArrays, s: int, i: int, j: int, y: float, noise: float) -> None:
    """Scalar update of state s's block for y = r(i) − r(j) + v (j < 0: y = r(i) + v), Var v = noise."""
    blk = _block(f, s)
    n = f.block_len[s]
    u = np.empty(n)
    for m in range(n):
        u[m] = _cov(blk, m, i) - (_cov(blk, m, j) if j >= 0 else 0.0)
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
        row = blk[a]
        for b in range(a + 1):  # the row view lets the loop vectorise; the upper triangle is never read
            row[b] -= ua * u[b]


@njit(cache=True)
def ef_step(f: EntryFilterArrays, s: int, code: int, g: float) -> float:
    """Feed the global reward ``g`` of the step taken in entry (s, code); returns r̂(s, code).
    The caller has made room (`ef_needs_room`)."""
    sc = f.sc
    t = int(sc[_T])
    mu, var = noise_parameters(f.history, t, sc[_MU0], sc[_VAR0], sc[_MINVAR], f.counted)
    sc[_MU], sc[_VAR] = mu, var
    k = _slot(f, s, code)
    prev_s, prev_k = int(sc[_PREVS]), int(sc[_PREVK])
    # with the link cut, b's jump at a change of state is no sample of z: §4.2.2.3 leaves it out
    f.counted[t % f.history.shape[0]] = 0.0 if sc[_CUT] > 0 and prev_s != s else 1.0
    if t == 0:  # b ~ N(0, 1) a priori (P0 = I), then the prediction adds μ and σ²
        _measure(f, s, k, -1, g - mu, 1.0 + var)
    elif prev_s != s:  # b forgets the old block; its mean and variance carry over unless cut
        if sc[_CUT] == 0.0:
            _measure(f, s, k, -1, g - sc[_PREVG] + f.r_hat[prev_s, f.slot_code[prev_s, prev_k]] - mu,
                     sc[_PREVV] + var + sc[_CHANGE])
    elif prev_k != k:
        _measure(f, s, k, prev_k, g - sc[_PREVG] - mu, var)
    r = f.r_hat[s, code]
    f.history[t % f.history.shape[0]] = g - r
    sc[_PREVV] = _block(f, s)[k, k]  # Var(b) = Var(r(e_t)) once b is pinned
    sc[_T] = t + 1
    sc[_PREVG] = g
    sc[_PREVS] = s
    sc[_PREVK] = k
    return r


class EntryFilter(NoiseEstimate):
    """One robot's entry-indexed reward filter with the thesis's defaults (σ² = 0.1, μ = 0, n = 201)."""

    T, MU, VAR = _T, _MU, _VAR

    def __init__(self, n_states: int, width: int, *, mu0: float = 0.0, var0: float = 0.1, window: int = 201,
                 min_var: float = 1e-9, change_var: float = 0.0, pool: int = 1 << 16, cut: bool = False) -> None:
        if n_states <= 0 or width <= 0:
            raise ValueError(f"n_states, width: must be > 0, got {n_states}, {width}")
        check_noise_settings(window, var0, min_var)
        if change_var < 0:
            raise ValueError(f"change_var: must be >= 0, got {change_var}")
        self.f = new_entry_filter(n_states, width, mu0, var0, window, min_var, change_var, pool, cut)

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
        while ef_needs_room(self.f):
            self.f = ef_grown(self.f)
        return float(ef_step(self.f, int(state), int(code), float(g)))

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
