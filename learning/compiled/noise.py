"""μ and σ² of the reward filters' noise process (thesis §4.2.2.3), compiled."""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["noise_parameters"]


@njit(cache=True)
def noise_parameters(history: np.ndarray, t: int, mu0: float, var0: float, min_var: float,
                     counted: np.ndarray) -> tuple[float, float]:
    """μ and σ² for step ``t``: the initial guess for the first n = len(history) steps, then
    the mean and variance of the n − 1 increments of the last n values of b̂, which
    ``history`` holds as a ring (b̂ of step u at u mod n). σ² never falls below ``min_var``.

    When ``counted`` is a ring like ``history`` (1 where the increment into that value is a
    sample of z), only those increments count, and with fewer than two the initial guess
    holds; an empty ``counted`` counts every increment, as §4.2.2.3 prints it."""
    n = history.shape[0]
    if t < n:
        return mu0, max(var0, min_var)
    masked = counted.shape[0] == n
    start = t % n  # ring position of the oldest of the last n values
    total, count = 0.0, 0
    prev, j = history[start], start
    for _ in range(n - 1):  # the ring in age order, without a modulo per value
        j = j + 1 if j + 1 < n else 0
        cur = history[j]
        if not masked or counted[j] > 0:
            total += cur - prev
            count += 1
        prev = cur
    if count < 2:
        return mu0, max(var0, min_var)
    mu = total / count
    acc = 0.0
    prev, j = history[start], start
    for _ in range(n - 1):
        j = j + 1 if j + 1 < n else 0
        cur = history[j]
        if not masked or counted[j] > 0:
            dev = cur - prev - mu
            acc += dev * dev
        prev = cur
    return mu, max(acc / count, min_var)
