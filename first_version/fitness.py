"""The GA's fitness (thesis eq 3.9–3.10).

Fitness = C for sweeping when a removable obstacle is in the path, 0 for sweeping when
none is, otherwise M = (k1|F| + k2(1 + cos θ)² + k3/|Γ| + k4·S + k5/(1 + cos τ)²) / Σk,
θ the angle between the net force and the goal direction, Γ the net torque, S the area of
the polygon of the robots' push points, τ the angle between the net force and the
closest obstacle's direction. Two terms divide by quantities that can vanish (|Γ| = 0,
τ = π); they get a floor ``eps`` (our choice; the thesis calibrates k1–k5 by trial).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from first_version.strategy import SWEEP, Strategy, net_wrench

__all__ = ["FitnessWeights", "fitness", "removable_in_path", "polygon_area"]


@dataclass(frozen=True)
class FitnessWeights:
    k: tuple[float, float, float, float, float] = (0.3, 0.35, 0.1, 0.15, 0.1)
    C: float = 100.0  # above every M a strategy can score here, so a needed sweep always wins
    eps_torque: float = 10.0
    eps_tau: float = 0.25
    force_scale: float = 30.0  # |F| and S scaled so that the terms are comparable
    area_scale: float = 10_000.0


def polygon_area(points: Sequence[tuple[float, float]]) -> float:
    """Shoelace area of the points in the order of their angle about their centroid."""
    if len(points) < 3:
        return 0.0
    cx, cy = sum(p[0] for p in points) / len(points), sum(p[1] for p in points) / len(points)
    pts = sorted(points, key=lambda p: math.atan2(p[1] - cy, p[0] - cx))
    return 0.5 * abs(sum(pts[i][0] * pts[(i + 1) % len(pts)][1] - pts[(i + 1) % len(pts)][0] * pts[i][1]
                         for i in range(len(pts))))


def removable_in_path(box: tuple[float, float, float], goal: Sequence[float], obstacles: np.ndarray,
                      removable: np.ndarray, reach: float, clearance: float) -> bool:
    """A removable obstacle within ``reach`` ahead along the box→goal line, closer to it than ``clearance``."""
    bx, by = box[0], box[1]
    gx, gy = goal[0] - bx, goal[1] - by
    g = math.hypot(gx, gy) or 1.0
    ux, uy = gx / g, gy / g
    for (ox, oy, r), rem in zip(obstacles, removable):
        if not rem:
            continue
        along = (ox - bx) * ux + (oy - by) * uy
        across = abs(-(ox - bx) * uy + (oy - by) * ux)
        if 0 < along < min(reach, g) and across < clearance + r:
            return True
    return False


def fitness(candidate: Strategy | str, box: tuple[float, float, float], goal: Sequence[float], obstacles: np.ndarray,
            sweep_needed: bool, half_l: float, half_w: float, w: FitnessWeights = FitnessWeights()) -> float:
    if candidate == SWEEP:
        return w.C if sweep_needed else 0.0  # eq 3.9
    assert not isinstance(candidate, str)
    force, torque, points = net_wrench(candidate, box, half_l, half_w)
    f = float(np.linalg.norm(force))
    to_goal = np.array([goal[0] - box[0], goal[1] - box[1]])
    cos_theta = float(force @ to_goal) / (f * np.linalg.norm(to_goal)) if f > 1e-12 else -1.0
    if len(obstacles):
        d = np.asarray(obstacles)[:, :2] - np.array(box[:2])
        nearest = d[int(np.argmin(np.hypot(d[:, 0], d[:, 1])))]
        cos_tau = float(force @ nearest) / (f * np.linalg.norm(nearest)) if f > 1e-12 else 1.0
    else:
        cos_tau = -1.0  # no obstacle: as far from the force's way as can be
    k1, k2, k3, k4, k5 = w.k
    m = (k1 * f / w.force_scale + k2 * (1 + cos_theta) ** 2 + k3 / max(abs(torque) / w.force_scale, w.eps_torque / w.force_scale)
         + k4 * polygon_area(points) / w.area_scale + k5 / max((1 + cos_tau) ** 2, w.eps_tau))
    return m / sum(w.k)  # eq 3.10
