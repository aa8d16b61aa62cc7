"""The global reward (thesis eq 3.15-3.18), its three terms kept apart for logging."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kernels.geometry import obstacle_detected

__all__ = ["distance_term", "rotation_term", "obstacle_term", "closest_detected_obstacle", "step_reward"]

# When the pushes cancel there is no net-force direction; the obstacle term then takes
# the angle of a push perpendicular to the obstacle (a documented choice: docs/architecture.md §8).
NO_FORCE_PSI = math.pi / 2.0


@njit(cache=True)
def distance_term(d_old: float, d_new: float, c_d: float) -> float:
    """Eq 3.15: R_distance = (Dist_old − Dist_new)·c_d."""
    return (d_old - d_new) * c_d


@njit(cache=True)
def rotation_term(dalpha: float) -> float:
    """Eq 3.16: R_rotation = cos(α2 − α1) − 0.9 (radians)."""
    return math.cos(dalpha) - 0.9


@njit(cache=True)
def closest_detected_obstacle(bx: float, by: float, radius: float, obstacles: np.ndarray, active: np.ndarray) -> int:
    """Index of the detected obstacle nearest the box centre (edge distance), or −1."""
    best = -1
    best_d = np.inf
    for j in range(obstacles.shape[0]):
        if not active[j]:
            continue
        ox, oy, r = obstacles[j, 0], obstacles[j, 1], obstacles[j, 2]
        if obstacle_detected(bx, by, radius, ox, oy, r):
            d = math.hypot(ox - bx, oy - by) - r
            if d < best_d:
                best_d = d
                best = j
    return best


@njit(cache=True)
def obstacle_term(
    bx: float, by: float, fwx: float, fwy: float, radius: float, obstacles: np.ndarray, active: np.ndarray
) -> float:
    """Eq 3.17: 1.0 with no obstacle detected, else 1.5·(sin(ψ/2) − 0.3).

    ψ ∈ [0, π] is the angle between the world-frame net force and the direction from the
    box centre to the closest detected obstacle: pushing straight at it gives −0.45,
    pushing straight away 1.05.
    """
    j = closest_detected_obstacle(bx, by, radius, obstacles, active)
    if j < 0:
        return 1.0
    norm_f = math.hypot(fwx, fwy)
    if norm_f < 1e-12:
        psi = NO_FORCE_PSI
    else:
        ox = obstacles[j, 0] - bx
        oy = obstacles[j, 1] - by
        norm_o = math.hypot(ox, oy)
        if norm_o < 1e-12:
            psi = 0.0
        else:
            cosang = (fwx * ox + fwy * oy) / (norm_f * norm_o)
            psi = math.acos(min(1.0, max(-1.0, cosang)))
    return 1.5 * (math.sin(psi / 2.0) - 0.3)


@njit(cache=True)
def step_reward(
    before: tuple[float, float, float], after: tuple[float, float, float], goal_x: float, goal_y: float,
    fwx: float, fwy: float, c_d: float, radius: float, weights: tuple[float, float, float],
    obstacles: np.ndarray, active: np.ndarray,
) -> tuple[float, float, float, float, float]:
    """Eq 3.18 for a step from pose ``before`` to ``after`` under the world-frame net force
    (fwx, fwy): (w1·r_d + w2·r_r + w3·r_o, r_d, r_r, r_o, the new distance to the goal).
    The one composition both worlds use, kinematic and physics."""
    d_old = math.hypot(goal_x - before[0], goal_y - before[1])
    d_new = math.hypot(goal_x - after[0], goal_y - after[1])
    r_d = distance_term(d_old, d_new, c_d)
    r_r = rotation_term(after[2] - before[2])
    r_o = obstacle_term(before[0], before[1], fwx, fwy, radius, obstacles, active)
    return weights[0] * r_d + weights[1] * r_r + weights[2] * r_o, r_d, r_r, r_o, d_new
