"""The navigation potential function of Rimon & Koditschek (1992) that the thesis's local
planner descends (eq 2.1–2.5, Alg 2.1), and the local-minimum detector of §2.5.

The local environment is a disc (centre c₀, radius r₀) with disc obstacles inside.
β₀ = r₀² − |q − c₀|² (eq 2.1), βᵢ = |q − cᵢ|² − rᵢ² (eq 2.2), γ_k = |q − g|^{2k} (eq 2.4),
φ = |q − g|² / (γ_k + β)^{1/k} (eq 2.5). The thesis prints β as the *sum* of the βᵢ
(eq 2.3); that sum does not vanish on an obstacle's boundary, so it does not keep a
path off the obstacles. Rimon & Koditschek's function, which has the unique minimum the
thesis relies on, uses the *product*; that is our default (``combine="product"``), the
printed sum is kept as an option. Computation is in coordinates scaled by r₀ so that
powers stay O(1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from learning.planning.arbitration import detector_observe, detector_reset, new_arbitration

__all__ = ["LocalEnvironment", "clearance", "potential", "gradient", "descend", "DescentResult", "LocalMinimumDetector"]


def clearance(centre: Sequence[float], radius: float, obstacles: Sequence[Sequence[float]],
              q: Sequence[float]) -> float:
    """Distance from ``q`` to the nearest boundary of a disc environment with disc obstacles."""
    x, y = q[0], q[1]
    d = radius - math.hypot(x - centre[0], y - centre[1])
    for ox, oy, r in obstacles:
        d = min(d, math.hypot(x - ox, y - oy) - r)
    return d


@dataclass(frozen=True)
class LocalEnvironment:
    centre: tuple[float, float]
    radius: float
    obstacles: tuple[tuple[float, float, float], ...]  # (x, y, r)
    goal: tuple[float, float]
    k: float = 10.0
    combine: str = "product"

    def __post_init__(self) -> None:
        if self.radius <= 0:
            raise ValueError(f"radius: must be > 0, got {self.radius}")
        if self.k < 1:
            raise ValueError(f"k: must be >= 1 (eq 2.4), got {self.k}")
        if self.combine not in ("product", "sum"):
            raise ValueError(f"combine: 'product' (Rimon–Koditschek) or 'sum' (eq 2.3 as printed), not {self.combine!r}")
        if not self.free(self.goal):
            raise ValueError(f"goal {self.goal}: inside an obstacle or outside the local environment")

    def clearance(self, q: Sequence[float]) -> float:
        """Distance from ``q`` to the nearest boundary (an obstacle's edge or the outer circle)."""
        return clearance(self.centre, self.radius, self.obstacles, q)

    def free(self, q: Sequence[float]) -> bool:
        return self.clearance(q) > 0


def _scaled(env: LocalEnvironment, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(u, goal, obstacles) in coordinates centred on c₀ and scaled by r₀."""
    c = np.asarray(env.centre, dtype=float)
    u = (np.asarray(q, dtype=float) - c) / env.radius
    g = (np.asarray(env.goal, dtype=float) - c) / env.radius
    obs = np.array([[(ox - c[0]) / env.radius, (oy - c[1]) / env.radius, r / env.radius]
                    for ox, oy, r in env.obstacles], dtype=float).reshape(-1, 3)
    return u, g, obs


def _beta_terms(u: np.ndarray, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The βᵢ (eq 2.1–2.2, scaled) and their gradients."""
    betas = [1.0 - float(u @ u)]
    grads = [-2.0 * u]
    for ox, oy, r in obs:
        d = u - np.array([ox, oy])
        betas.append(float(d @ d) - r * r)
        grads.append(2.0 * d)
    return np.array(betas), np.array(grads)


def _beta(env: LocalEnvironment, u: np.ndarray, obs: np.ndarray) -> tuple[float, np.ndarray]:
    b, gb = _beta_terms(u, obs)
    if env.combine == "sum":
        return float(b.sum()), gb.sum(axis=0)
    total = float(np.prod(b))
    grad = np.zeros(2)
    for i in range(len(b)):  # product rule, without dividing by a βᵢ that may be 0
        grad += gb[i] * float(np.prod(np.delete(b, i)))
    return total, grad


def potential(env: LocalEnvironment, q: Sequence[float]) -> float:
    """φ(q) of eq 2.5: 0 at the goal, 1 on every boundary (product form), in between inside."""
    u, g, obs = _scaled(env, np.asarray(q, dtype=float))
    d2 = float((u - g) @ (u - g))
    beta, _ = _beta(env, u, obs)
    denom = d2 ** env.k + beta
    if denom <= 0:
        return 1.0  # on or outside a boundary
    return min(1.0, d2 / denom ** (1.0 / env.k))


def gradient(env: LocalEnvironment, q: Sequence[float]) -> np.ndarray:
    """∇φ(q) in world units (analytic)."""
    u, g, obs = _scaled(env, np.asarray(q, dtype=float))
    e = u - g
    d2 = float(e @ e)
    beta, gbeta = _beta(env, u, obs)
    k = env.k
    denom = d2 ** k + beta
    if denom <= 0:
        return np.zeros(2)
    grad_d2 = 2.0 * e
    grad_denom = k * d2 ** (k - 1) * grad_d2 + gbeta
    grad_u = denom ** (-1.0 / k) * grad_d2 - (d2 / k) * denom ** (-1.0 / k - 1.0) * grad_denom
    return grad_u / env.radius


@dataclass
class DescentResult:
    path: list[tuple[float, float]]
    reached: bool
    min_clearance: float


def descend(env: LocalEnvironment, start: Sequence[float], *, tolerance: float = 1.0, eps: float = 1e-12,
            max_step: float | None = None, clearance_share: float = 0.5, max_iterations: int = 5000) -> DescentResult:
    """Alg 2.1: step against ∇φ until |∇φ| ≤ ε or within ``tolerance`` of the goal.

    The step size α(i) follows the thesis's hint (the distance to the nearest obstacle or
    to the goal): min(max_step, ``clearance_share`` × clearance, distance to the goal), along
    the unit descent direction, so a step can never jump into an obstacle. (Alg 2.1 prints
    ``+ α∇φ``; descending needs the minus.)"""
    if not env.free(start):
        raise ValueError(f"start {tuple(start)}: inside an obstacle or outside the local environment")
    max_step = env.radius / 20.0 if max_step is None else max_step
    q = np.asarray(start, dtype=float)
    goal = np.asarray(env.goal, dtype=float)
    path = [(float(q[0]), float(q[1]))]
    min_clear = env.clearance(q)
    for _ in range(max_iterations):
        to_goal = float(np.linalg.norm(goal - q))
        if to_goal <= tolerance:
            return DescentResult(path, True, min_clear)
        g = gradient(env, q)
        norm = float(np.linalg.norm(g))
        if norm <= eps:
            break
        step = min(max_step, clearance_share * env.clearance(q), to_goal)
        q = q - step * g / norm
        path.append((float(q[0]), float(q[1])))
        min_clear = min(min_clear, env.clearance(q))
    return DescentResult(path, float(np.linalg.norm(goal - q)) <= tolerance, min_clear)


class LocalMinimumDetector:
    """§2.5: n (≥ 3) successive positions within ε_m of the first ⇒ probably a local minimum
    (the compiled detector of `arbitration`, which the trainer's round loop runs too)."""

    def __init__(self, n: int = 3, eps: float = 5.0) -> None:
        self.state = new_arbitration(n, eps)
        self.n, self.eps = n, eps

    def observe(self, q: Sequence[float]) -> bool:
        """Add a position; True when the last n moves all stayed within ε_m of where they began."""
        return bool(detector_observe(self.state, float(q[0]), float(q[1])))

    def reset(self) -> None:
        detector_reset(self.state)
