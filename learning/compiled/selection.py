"""Action selection and table updates (thesis eq 3.6, 3.7, 3.19, 4.1, 4.2), compiled, pure, and
driven by an explicit PRNG state; and each learner's selection rule built on them."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kernels import rng as prng
from learning.compiled.joint import untaken_action

__all__ = ["boltzmann_index", "greedy_index", "q_update", "glie_probability", "iql_select", "sqkf_select",
           "teamq_select", "own_action"]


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


@njit(cache=True)
def iql_select(table: np.ndarray, s: int, tau: float, p_random: float, rng_state: np.ndarray) -> int:
    """With probability p_random a uniform action, otherwise a draw from eq 3.6."""
    if prng.uniform(rng_state) < p_random:
        return prng.randint(rng_state, table.shape[1])
    return boltzmann_index(table[s], tau, rng_state)


@njit(cache=True)
def sqkf_select(table: np.ndarray, s: int, code: int, taken: int, position: int, n_actions: int, tau: float,
                rng_state: np.ndarray) -> int:
    """Eq 4.1 over the untaken actions, using Q_i(s, prefix, a)."""
    k = n_actions - position
    values = np.empty(k)
    base = code * k
    for r in range(k):
        values[r] = table[s, base + r]
    return untaken_action(taken, boltzmann_index(values, tau, rng_state), n_actions)


@njit(cache=True)
def teamq_select(table: np.ndarray, visits: np.ndarray, s: int, c_r: float, p_threshold: float,
                 rng_state: np.ndarray) -> int:
    """Count the visit to s, then a random joint action with P_random (eq 3.19), else greedy."""
    visits[s] += 1
    if prng.uniform(rng_state) < glie_probability(visits[s], c_r, p_threshold):
        return prng.randint(rng_state, table.shape[1])
    return greedy_index(table[s], rng_state)


@njit(cache=True)
def own_action(joint: int, position: int, n_robots: int, n_actions: int) -> int:
    """Robot ``position``'s digit of a joint-action index (robot 0 most significant)."""
    for _ in range(n_robots - 1 - position):
        joint //= n_actions
    return joint % n_actions
