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
from types import ModuleType

import numpy as np

from learning.learners.filter_arrays import _KP, _NN, _MU, _T, _VAR, MAX_PENDING, SC_FIELDS, FilterArrays, new_filter
from learning.learners.kernels import load_kernels
from learning.learners.noise import NoiseEstimate, check_noise_settings

__all__ = ["RewardFilter", "FilterArrays", "new_filter", "grown", "filter_to_arrays", "filter_from_arrays",
           "SC_FIELDS"]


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


class RewardFilter(NoiseEstimate):
    """One robot's reward filter with the thesis's defaults (σ² = 0.1, μ = 0, n = 201)."""

    T, MU, VAR = _T, _MU, _VAR

    def __init__(self, n_states: int, *, mu0: float = 0.0, var0: float = 0.1, window: int = 201,
                 min_var: float = 1e-9, capacity: int = 256, kernels: str = "compiled") -> None:
        """``kernels``: the compiled arithmetic, or the ``plain`` one a robot process runs."""
        if n_states <= 0:
            raise ValueError(f"n_states: must be > 0, got {n_states}")
        check_noise_settings(window, var0, min_var)
        self.n_states = n_states
        self.f = new_filter(n_states, min(capacity, n_states), mu0, var0, window, min_var)
        self.ops = load_kernels(kernels)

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
        step = self.ops.kf_step
        while True:
            r = step(self.f, state, float(g))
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
            t = self.ops.kf_run(self.f, states, rewards, t, out)
            if t < len(states):
                self.f = grown(self.f)
        return out

    def estimates(self) -> np.ndarray:
        """r̂ for every state."""
        out = np.zeros(self.n_states)
        seen = self.f.node_of >= 0
        out[seen] = self.f.r_hat[self.f.node_of[seen]]
        return out

    def arrays(self) -> dict[str, np.ndarray]:
        return filter_to_arrays(self.f, self.ops)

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


def filter_to_arrays(f: FilterArrays, ops: ModuleType | None = None) -> dict[str, np.ndarray]:
    """Named arrays for saving: the covariance trimmed to the visited states, nothing pending
    (folded with ``ops``' arithmetic, the compiled one unless given)."""
    (ops or load_kernels("compiled")).kf_flush(f)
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
