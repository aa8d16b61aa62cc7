"""Move to a Location ⇄ Obstacle Avoidance (Fig 2.9/2.10) as a competitive composite
(Fig 2.7): avoidance subsumes moving whenever an obstacle is close ahead.

Stimuli are in the world frame: ``goal`` points at the next waypoint (strength 1);
``obstacle`` points at the nearest obstacle within reach, with strength rising from 0 at
``reach`` to 1 at contact. The avoidance response steers away from the obstacle and
round it on the side of the goal."""

from __future__ import annotations

import math
from typing import Sequence

from robot_model.behaviours.composite import Competitive
from robot_model.behaviours.core import Response, SRBehaviour, Stimulus

__all__ = ["navigation", "stimuli", "AVOIDING", "MOVING"]

AVOIDING, MOVING = "obstacle_avoidance", "move_to_location"


def _toward(s: Stimulus) -> Response:
    return Response(s.direction[0], s.direction[1], 0.0)


def navigation(avoid_gain: float = 1.0, threshold: float = 0.0) -> Competitive:
    """The composite; ``respond`` needs a ``goal`` and may get an ``obstacle`` stimulus whose
    ``direction`` is (d_x, d_y) to the obstacle; the side to pass on comes in via
    `stimuli` (folded into the direction it gives avoidance)."""
    avoid = SRBehaviour(AVOIDING, "obstacle", _toward, threshold=threshold, gain=avoid_gain)
    move = SRBehaviour(MOVING, "goal", _toward)
    return Competitive("move_to_a_location", [avoid, move])


def stimuli(position: Sequence[float], heading: float, goal: Sequence[float],
            obstacles: Sequence[Sequence[float]], reach: float) -> dict[str, Stimulus]:
    """What the robot senses: the goal's direction, and the nearest obstacle ahead within
    ``reach`` (an escape direction already combining away-from and round-towards-the-goal)."""
    x, y = position[0], position[1]
    gx, gy = goal[0] - x, goal[1] - y
    gn = math.hypot(gx, gy) or 1.0
    out = {"goal": Stimulus("goal", 1.0, (gx / gn, gy / gn))}
    best = None
    for ox, oy, r in obstacles:
        dx, dy = ox - x, oy - y
        dist = math.hypot(dx, dy)
        gap = dist - r
        ahead = dx * math.cos(heading) + dy * math.sin(heading) > 0
        if gap < reach and ahead and dist > 0 and (best is None or gap < best[0]):
            best = (gap, dx / dist, dy / dist)
    if best is not None:
        gap, ux, uy = best
        side = 1.0 if (-uy * gx + ux * gy) >= 0 else -1.0  # the perpendicular nearer the goal
        ex, ey = -ux + side * -uy, -uy + side * ux
        en = math.hypot(ex, ey)
        out["obstacle"] = Stimulus("obstacle", max(0.0, 1.0 - max(gap, 0.0) / reach), (ex / en, ey / en))
    return out
