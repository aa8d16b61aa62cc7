"""Cooperation strategies (thesis Fig 3.6) and the world state of Fig 3.5.

A robot's part of a strategy is (α, β, F): α (degrees) is the polar angle, in the box
frame, of the point on the box's boundary where it pushes; β (degrees) the direction of
its push relative to the inward normal there (0 = straight in); F the force's size. The
thesis shows (α, β) only in a figure; this reading keeps every push on the box and
pointing into it (|β| < 90°). ``SWEEP`` is the special action of Fig 3.12.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from protocol.actions import box_to_world

__all__ = ["Push", "Strategy", "SWEEP", "boundary_point", "net_wrench", "state_code", "N_SECTORS"]

N_SECTORS = 16


@dataclass(frozen=True)
class Push:
    alpha: float  # degrees
    beta: float  # degrees, |β| < 90
    force: float  # ≥ 0


Strategy = tuple[Push, ...]
SWEEP = "sweep"


def boundary_point(alpha_deg: float, half_l: float, half_w: float) -> tuple[tuple[float, float], tuple[float, float]]:
    """Where the ray from the box centre at α meets the rectangle, and the inward normal there (box frame)."""
    a = math.radians(alpha_deg)
    c, s = math.cos(a), math.sin(a)
    tx = half_l / abs(c) if abs(c) > 1e-12 else math.inf
    ty = half_w / abs(s) if abs(s) > 1e-12 else math.inf
    if tx <= ty:
        return (math.copysign(half_l, c), tx * s), (-math.copysign(1.0, c), 0.0)
    return (ty * c, math.copysign(half_w, s)), (0.0, -math.copysign(1.0, s))


def net_wrench(strategy: Strategy, box: tuple[float, float, float], half_l: float,
               half_w: float) -> tuple[np.ndarray, float, list[tuple[float, float]]]:
    """(net force in the world frame, net torque about the box centre, the push points in the world)."""
    fx = fy = torque = 0.0
    points = []
    for p in strategy:
        (px, py), (nx, ny) = boundary_point(p.alpha, half_l, half_w)
        b = math.radians(p.beta)
        dx, dy = nx * math.cos(b) - ny * math.sin(b), nx * math.sin(b) + ny * math.cos(b)
        fbx, fby = p.force * dx, p.force * dy
        torque += px * fby - py * fbx
        c, s = math.cos(box[2]), math.sin(box[2])
        fx += c * fbx - s * fby
        fy += s * fbx + c * fby
        points.append(box_to_world(box, (px, py)))
    return np.array([fx, fy]), torque, points


def state_code(box: tuple[float, float, float], goal: Sequence[float], obstacles: np.ndarray, radius: float,
               theta_bins: int = 16) -> tuple[int, int]:
    """Fig 3.5: (goal-angle bin, 16-bit code of the sectors round the box holding an obstacle
    within the detection radius), both in the box frame."""
    bx, by, ba = box
    code = 0
    for ox, oy, r in obstacles:
        if math.hypot(ox - bx, oy - by) > radius + r:
            continue
        ang = (math.degrees(math.atan2(oy - by, ox - bx) - ba)) % 360.0
        code |= 1 << (int(ang // (360.0 / N_SECTORS)) % N_SECTORS)
    theta = (math.degrees(math.atan2(goal[1] - by, goal[0] - bx) - ba)) % 360.0
    return int(theta // (360.0 / theta_bins)) % theta_bins, code
