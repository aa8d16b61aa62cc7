"""The 13-bit state a robot perceives (thesis §3.4.3.1, Fig 3.14/3.15, eq 3.11), in plain Python:
what a robot process computes each step, with no compiler loaded. The same arithmetic, in the
same order, as the compiled `world.perception` the trainer and the env run; a test holds the two
equal.

Bits 5-12: the detection disc is cut into 8 sectors of 45° in the box frame; a bit is set when
a detected obstacle's centre lies in that sector (sector k → bit 5 + k, sector 0 starting at the
box's +x axis, counter-clockwise). Bits 0-4: INT(θ / 11.25°), θ ∈ [0°, 360°) the direction of
the goal in the box frame.
"""

from __future__ import annotations

import math
from typing import Iterable

__all__ = ["state_of"]

_SECTOR = 45.0
_GOAL_BIN = 360.0 / 32.0


def _bearing(bx: float, by: float, c: float, s: float, px: float, py: float) -> float:
    """Direction of (px, py) seen from the box, box frame, degrees in [0, 360)."""
    dx, dy = px - bx, py - by
    a = math.degrees(math.atan2(-s * dx + c * dy, c * dx + s * dy)) % 360.0
    return 0.0 if a >= 360.0 else a  # -1e-17 % 360 rounds to 360.0


def state_of(box: tuple[float, float, float], goal: tuple[float, float],
             obstacles: Iterable[tuple[float, float, float]], radius: float) -> int:
    """The state index 0..8191 for ``box`` = (x, y, heading rad), the goal and the obstacles present
    (x, y, r), with detection radius R (§3.5.2)."""
    bx, by, ba = box
    c, s = math.cos(ba), math.sin(ba)
    mask = 0
    for ox, oy, r in obstacles:
        dx, dy, reach = ox - bx, oy - by, radius + r
        if dx * dx + dy * dy < reach * reach:
            mask |= 1 << (5 + min(int(_bearing(bx, by, c, s, ox, oy) / _SECTOR), 7))
    return mask | min(int(_bearing(bx, by, c, s, goal[0], goal[1]) / _GOAL_BIN), 31)
