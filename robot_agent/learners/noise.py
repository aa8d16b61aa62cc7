"""Online estimate of the reward filters' noise process (thesis §4.2.2.3), shared by the
state-indexed and the entry-indexed filter."""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

__all__ = ["noise_parameters", "NoiseEstimate", "check_noise_settings"]


def check_noise_settings(window: int, var0: float, min_var: float) -> None:
    """ValueError naming the setting of §4.2.2.3's estimate that cannot work."""
    if window < 2:
        raise ValueError(f"window: need at least 2 b̂ values to estimate μ and σ², got {window}")
    if var0 <= 0:
        raise ValueError(f"var0: σ² must be > 0, got {var0}")
    if min_var <= 0:
        raise ValueError(f"min_var: the σ² floor must be > 0, got {min_var}")


class NoiseEstimate:
    """What both reward filters report of their noise process: their arrays ``f`` hold the
    scalars ``f.sc`` (step count at ``T``, μ at ``MU``, σ² at ``VAR``) and the b̂ ring ``f.history``."""

    f: Any
    T: int = 0
    MU: int
    VAR: int

    @property
    def steps(self) -> int:
        return int(self.f.sc[self.T])

    @property
    def mu(self) -> float:
        return float(self.f.sc[self.MU])

    @property
    def variance(self) -> float:
        return float(self.f.sc[self.VAR])

    @property
    def bias(self) -> float:
        """b̂ after the latest step."""
        t = self.steps
        return float(self.f.history[(t - 1) % len(self.f.history)]) if t else 0.0


@njit(cache=True)
def noise_parameters(history: np.ndarray, t: int, mu0: float, var0: float, min_var: float) -> tuple[float, float]:
    """μ and σ² for step ``t``: the initial guess for the first n = len(history) steps, then
    the mean and variance of the n − 1 increments of the last n values of b̂, which
    ``history`` holds as a ring (b̂ of step u at u mod n). σ² never falls below ``min_var``."""
    n = history.shape[0]
    if t < n:
        return mu0, max(var0, min_var)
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
    return mu, max(acc / (n - 1), min_var)
