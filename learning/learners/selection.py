"""Action-selection and table-update kernels shared by every learner (thesis eq 3.6,
3.7, 3.19, 4.1, 4.2). Compiled, pure, and driven by an explicit PRNG state."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kernels import rng as prng

__all__ = ["boltzmann_index", "greedy_index", "q_update", "glie_probability"]


@njit(cache=True)
def boltzmann_index(values: np.ndarray, tau: float, rng_state: np.ndarray) -> int:
    """Draw i with P(i) ∝ exp(values[i] / τ) (eq 3.6 / eq 4.1), overflow-safe.

    Subtracting the maximum keeps exp() finite for any τ > 0; as τ → 0 the draw
    becomes greedy with uniform tie-breaking, which is the thesis's τ schedule limit.
    """
    n = values.shape[0]
    vmax = values[0]
    for i in range(1, n):
        if values[i] > vmax:
            vmax = values[i]
    total = 0.0
    weights = np.empty(n)
    for i in range(n):
        w = math.exp((values[i] - vmax) / tau)
        weights[i] = w
        total += w
    u = prng.uniform(rng_state) * total
    acc = 0.0
    for i in range(n):
        acc += weights[i]
        if u < acc:
            return i
    return n - 1


@njit(cache=True)
def greedy_index(values: np.ndarray, rng_state: np.ndarray) -> int:
    """argmax with ties broken uniformly at random (reservoir sampling, one draw per tie)."""
    best = 0
    vmax = values[0]
    ties = 1
    for i in range(1, values.shape[0]):
        v = values[i]
        if v > vmax:
            vmax = v
            best = i
            ties = 1
        elif v == vmax:
            ties += 1
            if prng.randint(rng_state, ties) == 0:
                best = i
    return best


@njit(cache=True)
def q_update(table: np.ndarray, s: int, a: int, reward: float, s_next: int, eta: float, beta: float,
             terminal: bool) -> None:
    """Eq 3.7 / eq 4.2: Q ← (1 − η)Q + η(r + β·max Q(s′, ·)); no bootstrap past the goal."""
    target = reward
    if not terminal:
        row = table[s_next]
        best = row[0]
        for k in range(1, row.shape[0]):
            if row[k] > best:
                best = row[k]
        target += beta * best
    table[s, a] = (1.0 - eta) * table[s, a] + eta * target


@njit(cache=True)
def glie_probability(visits: int, c_r: float, p_threshold: float) -> float:
    """Eq 3.19: P_random = c_r / n(s) while that exceeds P_threshold, else P_threshold."""
    p = c_r / visits if visits > 0 else 1.0
    return p if p > p_threshold else p_threshold
