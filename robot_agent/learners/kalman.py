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
changes; memory is O(V²) instead of (|S|+1)². The estimates equal the dense filter's
(tested against filterpy). μ and σ² are re-estimated from the last ``window`` values
of b̂ once that many steps have passed (§4.2.2.3).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["RewardFilter", "kf_step", "kf_run", "kf_estimates", "new_filter_arrays", "SC_FIELDS"]

SC_FIELDS = ("t", "mu0", "var0", "window", "min_var", "prev_g", "prev_node", "n_nodes", "mu", "var")
(_T, _MU0, _VAR0, _WIN, _MINVAR, _PREVG, _PREVN, _NN, _MU, _VAR) = range(len(SC_FIELDS))


def new_filter_arrays(n_states: int, capacity: int, mu0: float, var0: float, window: int,
                      min_var: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(node_of, sigma, r_hat, history, scalars) for a fresh filter."""
    node_of = np.full(n_states, -1, dtype=np.int32)
    sigma = np.zeros((capacity, capacity), dtype=np.float64)
    r_hat = np.zeros(capacity, dtype=np.float64)
    history = np.zeros(window, dtype=np.float64)
    sc = np.zeros(len(SC_FIELDS), dtype=np.float64)
    sc[_MU0], sc[_VAR0], sc[_WIN], sc[_MINVAR] = mu0, var0, window, min_var
    sc[_MU], sc[_VAR] = mu0, var0
    sc[_PREVN] = -1
    return node_of, sigma, r_hat, history, sc


@njit(cache=True)
def _noise_parameters(history: np.ndarray, sc: np.ndarray) -> tuple[float, float]:
    """μ and σ² for the coming step: the initial guess for the first ``window`` steps,
    then the mean and variance of the b̂ increments over the last ``window`` values."""
    t = int(sc[_T])
    n = int(sc[_WIN])
    if t < n:
        return sc[_MU0], max(sc[_VAR0], sc[_MINVAR])
    start = t % n  # ring position of the oldest of the last n values
    first = history[start]
    last = history[(t - 1) % n]
    mu = (last - first) / (n - 1)
    acc = 0.0
    prev = first
    for k in range(1, n):
        cur = history[(start + k) % n]
        dev = cur - prev - mu
        acc += dev * dev
        prev = cur
    return mu, max(acc / (n - 1), sc[_MINVAR])


@njit(cache=True)
def _measure(sigma: np.ndarray, r_hat: np.ndarray, nn: int, i: int, j: int, y: float, noise: float) -> None:
    """Scalar update for y = r(i) − r(j) + v (j < 0: y = r(i) + v), Var v = noise."""
    u = np.empty(nn)
    if j >= 0:
        for k in range(nn):
            u[k] = sigma[k, i] - sigma[k, j]
        s = u[i] - u[j] + noise
        innov = y - (r_hat[i] - r_hat[j])
    else:
        for k in range(nn):
            u[k] = sigma[k, i]
        s = u[i] + noise
        innov = y - r_hat[i]
    gain = innov / s
    inv_s = 1.0 / s
    for k in range(nn):
        r_hat[k] += u[k] * gain
        uk = u[k] * inv_s
        row = sigma[k]
        for m in range(nn):
            row[m] -= uk * u[m]


@njit(cache=True)
def kf_step(node_of: np.ndarray, sigma: np.ndarray, r_hat: np.ndarray, history: np.ndarray,
            sc: np.ndarray, state: int, g: float) -> float:
    """Feed one global reward ``g`` observed in ``state``; return the filtered r̂(state).

    Returns NaN (and changes nothing) when a new state needs room the caller must
    first make with `grow`.
    """
    k = node_of[state]
    nn = int(sc[_NN])
    if k < 0:
        if nn >= sigma.shape[0]:
            return math.nan
        k = nn
        node_of[state] = k
        for m in range(nn):
            sigma[k, m] = 0.0
            sigma[m, k] = 0.0
        sigma[k, k] = 1.0
        r_hat[k] = 0.0
        nn += 1
        sc[_NN] = nn
    mu, var = _noise_parameters(history, sc)
    sc[_MU], sc[_VAR] = mu, var
    t = int(sc[_T])
    if t == 0:
        _measure(sigma, r_hat, nn, k, -1, g - mu, 1.0 + var)
    else:
        prev = int(sc[_PREVN])
        if prev != k:
            _measure(sigma, r_hat, nn, k, prev, g - sc[_PREVG] - mu, var)
    n = int(sc[_WIN])
    history[t % n] = g - r_hat[k]
    sc[_T] = t + 1
    sc[_PREVG] = g
    sc[_PREVN] = k
    return r_hat[k]


@njit(cache=True)
def kf_estimates(node_of: np.ndarray, r_hat: np.ndarray, out: np.ndarray) -> None:
    """Scatter r̂ into a full |S| vector (unvisited states keep their prior mean 0)."""
    for s in range(node_of.shape[0]):
        k = node_of[s]
        out[s] = r_hat[k] if k >= 0 else 0.0


class RewardFilter:
    """One robot's reward filter with the thesis's defaults (σ² = 0.1, μ = 0, n = 201)."""

    def __init__(self, n_states: int, *, mu0: float = 0.0, var0: float = 0.1, window: int = 201,
                 min_var: float = 1e-9, capacity: int = 256) -> None:
        if n_states <= 0:
            raise ValueError(f"n_states: must be > 0, got {n_states}")
        if window < 2:
            raise ValueError(f"window: need at least 2 b̂ values to estimate μ and σ², got {window}")
        if var0 <= 0:
            raise ValueError(f"var0: σ² must be > 0, got {var0}")
        self.n_states = n_states
        self.params = dict(mu0=mu0, var0=var0, window=window, min_var=min_var)
        self.node_of, self.sigma, self.r_hat, self.history, self.sc = new_filter_arrays(
            n_states, min(capacity, n_states), mu0, var0, window, min_var)

    @property
    def steps(self) -> int:
        return int(self.sc[_T])

    @property
    def n_visited(self) -> int:
        return int(self.sc[_NN])

    @property
    def mu(self) -> float:
        return float(self.sc[_MU])

    @property
    def variance(self) -> float:
        return float(self.sc[_VAR])

    @property
    def bias(self) -> float:
        """b̂ after the latest step."""
        t = self.steps
        return float(self.history[(t - 1) % len(self.history)]) if t else 0.0

    def grow(self) -> None:
        """Double the covariance capacity (bounded by |S|), keeping the estimates."""
        cap = self.sigma.shape[0]
        new_cap = min(self.n_states, max(2 * cap, 16))
        if new_cap == cap:
            raise RuntimeError("reward filter is already at full capacity")
        sigma = np.zeros((new_cap, new_cap))
        sigma[:cap, :cap] = self.sigma
        r_hat = np.zeros(new_cap)
        r_hat[:cap] = self.r_hat
        self.sigma, self.r_hat = sigma, r_hat

    def update(self, state: int, g: float) -> float:
        """Filter one global reward observed in ``state`` (the state the action was taken in)."""
        if not 0 <= state < self.n_states:
            raise ValueError(f"state: {state} outside 0..{self.n_states - 1}")
        while True:
            r = kf_step(self.node_of, self.sigma, self.r_hat, self.history, self.sc, state, float(g))
            if not math.isnan(r):
                return r
            self.grow()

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
            t = kf_run(self.node_of, self.sigma, self.r_hat, self.history, self.sc, states, rewards, t, out)
            if t < len(states):
                self.grow()
        return out

    def estimates(self) -> np.ndarray:
        """r̂ for every state."""
        out = np.zeros(self.n_states)
        kf_estimates(self.node_of, self.r_hat, out)
        return out

    def covariance_of(self, states: np.ndarray) -> np.ndarray:
        """Posterior covariance of r over the given states (prior 1 for unvisited ones)."""
        idx = self.node_of[np.asarray(states)]
        out = np.eye(len(idx))
        nn = self.n_visited
        for a, ka in enumerate(idx):
            for b, kb in enumerate(idx):
                if ka >= 0 and kb >= 0 and ka < nn and kb < nn:
                    out[a, b] = self.sigma[ka, kb]
        return out

    def arrays(self) -> dict[str, np.ndarray]:
        nn = self.n_visited
        return {"node_of": self.node_of, "sigma": self.sigma[:nn, :nn].copy(), "r_hat": self.r_hat[:nn].copy(),
                "history": self.history, "sc": self.sc}

    def load_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        nn = int(arrays["sc"][_NN])
        if arrays["node_of"].shape != (self.n_states,) or arrays["sigma"].shape != (nn, nn):
            raise ValueError("filter arrays do not match this filter's state count")
        if arrays["history"].shape != self.history.shape:
            raise ValueError(f"filter window: saved {arrays['history'].shape[0]}, configured {self.history.shape[0]}")
        cap = max(nn, 16)
        self.sigma = np.zeros((cap, cap))
        self.sigma[:nn, :nn] = arrays["sigma"]
        self.r_hat = np.zeros(cap)
        self.r_hat[:nn] = arrays["r_hat"]
        self.node_of = arrays["node_of"].astype(np.int32).copy()
        self.history = arrays["history"].astype(np.float64).copy()
        self.sc = arrays["sc"].astype(np.float64).copy()


@njit(cache=True)
def kf_run(node_of: np.ndarray, sigma: np.ndarray, r_hat: np.ndarray, history: np.ndarray, sc: np.ndarray,
           states: np.ndarray, rewards: np.ndarray, start: int, out: np.ndarray) -> int:
    """Filter a recorded stream from index ``start``; returns where it stopped (len = done,
    less = the filter needs `grow` first). Used by replay tools and the benchmark."""
    for t in range(start, states.shape[0]):
        r = kf_step(node_of, sigma, r_hat, history, sc, states[t], rewards[t])
        if math.isnan(r):
            return t
        out[t] = r
    return states.shape[0]
