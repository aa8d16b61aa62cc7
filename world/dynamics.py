"""Kinematic box response (thesis eq 3.12-3.14) and the no-overlap / stay-in-world rule.

The box translates by c_f·|ΣF| along the net-force direction and turns by c_t·Γ
*degrees*, Γ = Σ r_i × F_i in the box frame. A move that would overlap an obstacle or
leave the world is not made (docs/architecture.md §3).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kernels.geometry import to_box_frame

__all__ = ["net_push", "box_response", "box_overlaps_circle", "box_inside_world", "pose_is_free"]


@njit(cache=True)
def net_push(actions: np.ndarray, forces: np.ndarray, contacts: np.ndarray, directions: np.ndarray) -> tuple[float, float, float]:
    """Net force (box frame) and net torque Γ = Σ r × F of the robots' pushes."""
    fx = 0.0
    fy = 0.0
    torque = 0.0
    for i in range(actions.shape[0]):
        k = actions[i]
        px = forces[i] * directions[k, 0]
        py = forces[i] * directions[k, 1]
        fx += px
        fy += py
        torque += contacts[k, 0] * py - contacts[k, 1] * px
    return fx, fy, torque


@njit(cache=True)
def box_response(
    x: float, y: float, a: float, fx: float, fy: float, torque: float, c_f: float, c_t: float
) -> tuple[float, float, float, float, float]:
    """Eq 3.12-3.14: the pose after the push, and the net force in the world frame.

    c_f·|ΣF|·cos(γ + α) equals c_f times the world-frame x component of the box-frame
    net force, so the rotation of (fx, fy) by α gives both translations at once.
    """
    c = math.cos(a)
    s = math.sin(a)
    wx = c * fx - s * fy
    wy = s * fx + c * fy
    return x + c_f * wx, y + c_f * wy, a + math.radians(c_t * torque), wx, wy


@njit(cache=True)
def box_overlaps_circle(x: float, y: float, a: float, hl: float, hw: float, cx: float, cy: float, r: float) -> bool:
    """Does the rectangle (half sizes hl × hw) at pose (x, y, a) overlap the disc?"""
    lx, ly = to_box_frame(x, y, a, cx, cy)
    qx = min(max(lx, -hl), hl)
    qy = min(max(ly, -hw), hw)
    dx = lx - qx
    dy = ly - qy
    return dx * dx + dy * dy < r * r


@njit(cache=True)
def box_inside_world(x: float, y: float, a: float, hl: float, hw: float, width: float, height: float) -> bool:
    """Are all four corners of the box inside [0, width] × [0, height]?"""
    c = math.cos(a)
    s = math.sin(a)
    ex = abs(c * hl) + abs(s * hw)  # half extent of the rotated box along x
    ey = abs(s * hl) + abs(c * hw)
    return x - ex >= 0.0 and x + ex <= width and y - ey >= 0.0 and y + ey <= height


@njit(cache=True)
def pose_is_free(
    x: float, y: float, a: float, hl: float, hw: float, width: float, height: float,
    obstacles: np.ndarray, active: np.ndarray,
) -> bool:
    """A box pose is allowed when it is inside the world and touches no active obstacle."""
    if not box_inside_world(x, y, a, hl, hw, width, height):
        return False
    for j in range(obstacles.shape[0]):
        if active[j] and box_overlaps_circle(x, y, a, hl, hw, obstacles[j, 0], obstacles[j, 1], obstacles[j, 2]):
            return False
    return True
