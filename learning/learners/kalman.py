"""Kalman reward filter (thesis §4.2.2, after Chang, Ho & Kaelbling 2003), exact and sparse.

The textbook filter has state x = (r(1..|S|), b), A = I, noise only on b (mean μ,
variance σ²), and observes g_t = r(i_t) + b_t with Σ2 = 0, x0 = 0, P0 = I. Because the
observation is exact, b_t = g_t − r(i_t) holds in the posterior, and eliminating b turns
each step into a scalar measurement of the rewards alone:

* step 1:        g_1 − μ           = r(i_1)            + noise, variance 1 + σ²
* i_{t−1} → i_t: g_t − g_{t−1} − μ = r(i_t) − r(i_{t−1}) + noise, variance σ²
* same state:    no information about r; only b is re-pinned.

States never observed keep their prior (mean 0, variance 1, uncorrelated), so the
posterior needs a dense covariance only over the states seen so far (V of them). A
step costs O(1) when the state is unchanged and one O(V²) rank-1 update when it
changes; memory is O(V²) instead of (|S|+1)². The rank-1 downdates of the covariance
are kept as a short list of vectors (Σ = Σ0 − Σ_l w_l w_lᵀ, at most 64) and folded into
Σ0 with one BLAS matrix product every ≈ √(6V) changes: still ~2V² flops per change, but
at matrix-product speed instead of one memory-bound pass over Σ per change. The estimates equal the dense filter's (tested against filterpy). μ and σ² are re-estimated from the last ``window`` values
of b̂ once that many steps have passed (§4.2.2.3).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from learning.learners.noise import NoiseEstimate, check_noise_settings, noise_parameters

__all__ = ["RewardFilter", "FilterArrays", "new_filter", "grown", "kf_step", "kf_run", "kf_needs_room", "kf_flush",
           "kf_estimates", "SC_FIELDS"]

SC_FIELDS = ("t", "mu0", "var0", "window", "min_var", "prev_g", "prev_node", "n_nodes", "mu", "var", "pending")
(_T, _MU0, _VAR0, _WIN, _MINVAR, _PREVG, _PREVN, _NN, _MU, _VAR, _KP) = range(len(SC_FIELDS))
MAX_PENDING = 64


class FilterArrays(NamedTuple):
    """A filter's whole state. ``sigma`` is Σ0 over the first n_nodes visited states and
    ``pending`` holds the not yet folded downdate vectors w_l (one per row)."""

    node_of: np.ndarray   # int32[|S|]: state → row in sigma, −1 if never seen
    sigma: np.ndarray     # float64[cap, cap]
    pending: np.ndarray   # float64[MAX_PENDING, cap]
    r_hat: np.ndarray     # float64[cap]
    history: np.ndarray   # float64[window]: ring of the latest b̂ values
    sc: np.ndarray        # float64 scalars, see SC_FIELDS


def new_filter(n_states: int, capacity: int, mu0: float, var0: float, window: int, min_var: float) -> FilterArrays:
    """A fresh filter with room for ``capacity`` visited states."""
    sc = np.zeros(len(SC_FIELDS), dtype=np.float64)
    sc[_MU0], sc[_VAR0], sc[_WIN], sc[_MINVAR] = mu0, var0, window, min_var
    sc[_MU], sc[_VAR] = mu0, var0
    sc[_PREVN] = -1
    return FilterArrays(np.full(n_states, -1, dtype=np.int32), np.zeros((capacity, capacity)),
                        np.zeros((MAX_PENDING, capacity)), np.zeros(capacity), np.zeros(window), sc)


def grown(f: FilterArrays) -> FilterArrays:
    """The same filter with twice the room (at most |S|)."""
    cap = f.sigma.shape[0]
    new_cap = min(f.node_of.shape[0], max(2 * cap, 16))
    if new_cap == cap:
        raise RuntimeError("reward filter already covers every state")
    sigma = np.zeros((new_cap, new_cap))
    sigma[:cap, :cap] = f.sigma
    pending = np.zeros((MAX_PENDING, new_cap))
    pending[:, :cap] = f.pending
    r_hat = np.zeros(new_cap)
    r_hat[:cap] = f.r_hat
    return FilterArrays(f.node_of, sigma, pending, r_hat, f.history, f.sc)


@njit(cache=True)
def kf_needs_room(f: FilterArrays, state: int) -> bool:
    """Would a step in ``state`` overflow Σ (a first visit with every node taken)? The caller then calls `grown`."""
    return f.node_of[state] < 0 and int(f.sc[_NN]) >= f.sigma.shape[0]


@njit(cache=True)
def kf_flush(f: FilterArrays) -> None:
    """Fold the pending downdates into Σ0 with one matrix product (WᵀW is symmetric)."""
    kp = int(f.sc[_KP])
    if kp == 0:
        return
    nn = int(f.sc[_NN])
    w = np.ascontiguousarray(f.pending[:kp, :nn])
    prod = np.dot(w.T, w)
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


@njit(cache=True)
def kf_step(f: FilterArrays, state: int, g: float) -> float:
    """Feed one global reward ``g`` observed in ``state``; return the filtered r̂(state).

    Returns NaN (and changes nothing) when a new state needs room the caller must
    first make with `grown`.
    """
    sc = f.sc
    k = f.node_of[state]
    nn = int(sc[_NN])
    if k < 0:
        if nn >= f.sigma.shape[0]:
            return math.nan
        k = nn
        f.node_of[state] = k
        for m in range(nn):
            f.sigma[k, m] = 0.0
            f.sigma[m, k] = 0.0
        f.sigma[k, k] = 1.0
        for l in range(MAX_PENDING):
            f.pending[l, k] = 0.0
        f.r_hat[k] = 0.0
        nn += 1
        sc[_NN] = nn
    mu, var = noise_parameters(f.history, int(sc[_T]), sc[_MU0], sc[_VAR0], sc[_MINVAR], f.history[:0])
    sc[_MU], sc[_VAR] = mu, var
    t = int(sc[_T])
    if t == 0:
        _measure(f, nn, k, -1, g - mu, 1.0 + var)
    else:
        prev = int(sc[_PREVN])
        if prev != k:
            _measure(f, nn, k, prev, g - sc[_PREVG] - mu, var)
    n = int(sc[_WIN])
    f.history[t % n] = g - f.r_hat[k]
    sc[_T] = t + 1
    sc[_PREVG] = g
    sc[_PREVN] = k
    return f.r_hat[k]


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


@njit(cache=True)
def kf_estimates(f: FilterArrays, out: np.ndarray) -> None:
    """Scatter r̂ into a full |S| vector (unvisited states keep their prior mean 0)."""
    for s in range(f.node_of.shape[0]):
        k = f.node_of[s]
        out[s] = f.r_hat[k] if k >= 0 else 0.0


class RewardFilter(NoiseEstimate):
    """One robot's reward filter with the thesis's defaults (σ² = 0.1, μ = 0, n = 201)."""

    T, MU, VAR = _T, _MU, _VAR

    def __init__(self, n_states: int, *, mu0: float = 0.0, var0: float = 0.1, window: int = 201,
                 min_var: float = 1e-9, capacity: int = 256) -> None:
        if n_states <= 0:
            raise ValueError(f"n_states: must be > 0, got {n_states}")
        check_noise_settings(window, var0, min_var)
        self.n_states = n_states
        self.f = new_filter(n_states, min(capacity, n_states), mu0, var0, window, min_var)

    @property
    def n_visited(self) -> int:
        return int(self.f.sc[_NN])

    @property
    def nbytes(self) -> int:
        return sum(a.nbytes for a in self.f)

    def update(self, state: int, g: float) -> float:
        """Filter one global reward observed in ``state`` (the state the action was taken in)."""
        if not 0 <= state < self.n_states:
            raise ValueError(f"state: {state} outside 0..{self.n_states - 1}")
        while True:
            r = kf_step(self.f, state, float(g))
            if not math.isnan(r):
                return r
            self.f = grown(self.f)

    def run(self, states: np.ndarray, rewards: np.ndarray) -> np.ndarray:
        """Filter a whole recorded stream; returns r̂(state_t) for every step."""
        states = np.ascontiguousarray(states, dtype=np.int64)
        rewards = np.ascontiguousarray(rewards, dtype=np.float64)
        if states.shape != rewards.shape:
            raise ValueError(f"rewards: {rewards.shape[0]} values for {states.shape[0]} states")
        if len(states) and (states.min() < 0 or states.max() >= self.n_states):
            raise ValueError(f"states: values must lie in 0..{self.n_states - 1}")
        out = np.empty(len(states))
        t = 0
        while t < len(states):
            t = kf_run(self.f, states, rewards, t, out)
            if t < len(states):
                self.f = grown(self.f)
        return out

    def estimates(self) -> np.ndarray:
        """r̂ for every state."""
        out = np.zeros(self.n_states)
        kf_estimates(self.f, out)
        return out

    def arrays(self) -> dict[str, np.ndarray]:
        return filter_to_arrays(self.f)

    def saved(self) -> dict[str, np.ndarray]:
        """The filter's arrays as a learner saves them beside its tables (``kf_<name>``)."""
        return {f"kf_{k}": v for k, v in self.arrays().items()}

    def restore_saved(self, arrays: dict[str, np.ndarray]) -> None:
        """Load the ``kf_*`` arrays of a learner's saved state; ValueError if there are none."""
        kf = {k[3:]: v for k, v in arrays.items() if k.startswith("kf_")}
        if not kf:
            raise ValueError("kf_*: the saved learner has no Kalman filter state")
        self.load_arrays(kf)

    def load_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        f = filter_from_arrays(arrays)
        if f.node_of.shape != (self.n_states,):
            raise ValueError(f"kf_node_of: saved for {f.node_of.shape[0]} states, configured {self.n_states}")
        if f.history.shape != self.f.history.shape:
            raise ValueError(f"kf_history: saved window {f.history.shape[0]}, configured {self.f.history.shape[0]}")
        self.f = f


def filter_to_arrays(f: FilterArrays) -> dict[str, np.ndarray]:
    """Named arrays for saving: the covariance trimmed to the visited states, nothing pending."""
    kf_flush(f)
    nn = int(f.sc[_NN])
    return {"node_of": f.node_of.copy(), "sigma": f.sigma[:nn, :nn].copy(), "r_hat": f.r_hat[:nn].copy(),
            "history": f.history.copy(), "sc": f.sc.copy()}


def filter_from_arrays(arrays: dict[str, np.ndarray]) -> FilterArrays:
    """Inverse of `filter_to_arrays`; raises ValueError naming an inconsistent array."""
    for name in ("node_of", "sigma", "r_hat", "history", "sc"):
        if name not in arrays:
            raise ValueError(f"kf_{name}: missing from the saved filter")
    sc = arrays["sc"].astype(np.float64).copy()
    if sc.shape != (len(SC_FIELDS),):
        raise ValueError(f"kf_sc: expected {len(SC_FIELDS)} scalars, got {sc.shape}")
    nn = int(sc[_NN])
    if arrays["sigma"].shape != (nn, nn) or arrays["r_hat"].shape != (nn,):
        raise ValueError(f"kf_sigma: shape {arrays['sigma'].shape} does not match {nn} visited states")
    cap = max(nn, 16)
    sigma = np.zeros((cap, cap))
    sigma[:nn, :nn] = arrays["sigma"]
    r_hat = np.zeros(cap)
    r_hat[:nn] = arrays["r_hat"]
    sc[_KP] = 0
    return FilterArrays(arrays["node_of"].astype(np.int32).copy(), sigma, np.zeros((MAX_PENDING, cap)), r_hat,
                        arrays["history"].astype(np.float64).copy(), sc)
