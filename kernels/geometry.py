"""Compiled plane geometry shared by the env (box response, reward) and the robots
(perception): both must agree what "detected" and "box frame" mean (docs/architecture.md §3).

Poses are (x, y, heading) with the heading in radians, counter-clockwise from +x.
"""

from __future__ import annotations

import math

from numba import njit

__all__ = ["to_box_frame", "obstacle_detected", "wrap_degrees", "bearing_degrees"]


@njit(cache=True, inline="always")
def to_box_frame(bx: float, by: float, ba: float, px: float, py: float) -> tuple[float, float]:
    """World point (px, py) expressed in the frame of a box at (bx, by, ba)."""
    dx = px - bx
    dy = py - by
    c = math.cos(ba)
    s = math.sin(ba)
    return c * dx + s * dy, -s * dx + c * dy


@njit(cache=True, inline="always")
def obstacle_detected(bx: float, by: float, radius: float, ox: float, oy: float, orad: float) -> bool:
    """An obstacle is detected when its disc meets the detection disc around the box centre."""
    dx = ox - bx
    dy = oy - by
    reach = radius + orad
    return dx * dx + dy * dy < reach * reach


@njit(cache=True, inline="always")
def wrap_degrees(angle: float) -> float:
    """Map an angle in degrees into [0, 360)."""
    a = angle % 360.0
    if a >= 360.0:  # -1e-17 % 360 rounds to 360.0
        a = 0.0
    return a


@njit(cache=True, inline="always")
def bearing_degrees(bx: float, by: float, ba: float, px: float, py: float) -> float:
    """Direction of world point (px, py) seen from the box, in the box frame, in [0, 360)."""
    lx, ly = to_box_frame(bx, by, ba, px, py)
    return wrap_degrees(math.degrees(math.atan2(ly, lx)))
