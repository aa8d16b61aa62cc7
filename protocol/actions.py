"""The push-action table (thesis Fig 3.16; docs/architecture.md §3) and box-frame geometry.

Both ends of the wire must agree on what action ``k`` means, so the table is data in
``protocol``. Actions are numbered 0..5 in code; the thesis calls them a1..a6.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "PushAction",
    "ACTIONS",
    "N_ACTIONS",
    "CONTACTS",
    "DIRECTIONS",
    "action_by_name",
    "contact_point_world",
    "push_direction_world",
    "box_to_world",
    "world_to_box",
]


@dataclass(frozen=True)
class PushAction:
    """One push: the contact point on the box edge and the push direction, box frame."""

    index: int
    name: str
    contact: tuple[float, float]
    direction: tuple[float, float]


ACTIONS: tuple[PushAction, ...] = (
    PushAction(0, "a1", (-60.0, 0.0), (1.0, 0.0)),
    PushAction(1, "a2", (60.0, 0.0), (-1.0, 0.0)),
    PushAction(2, "a3", (-30.0, -40.0), (0.0, 1.0)),
    PushAction(3, "a4", (30.0, -40.0), (0.0, 1.0)),
    PushAction(4, "a5", (-30.0, 40.0), (0.0, -1.0)),
    PushAction(5, "a6", (30.0, 40.0), (0.0, -1.0)),
)
N_ACTIONS = len(ACTIONS)

# Array views of the table for vectorised and compiled code (read-only).
CONTACTS = np.array([a.contact for a in ACTIONS], dtype=np.float64)
DIRECTIONS = np.array([a.direction for a in ACTIONS], dtype=np.float64)
CONTACTS.setflags(write=False)
DIRECTIONS.setflags(write=False)


def action_by_name(name: str) -> PushAction:
    """Look up an action by its thesis name (``"a1"`` … ``"a6"``)."""
    for action in ACTIONS:
        if action.name == name:
            return action
    raise KeyError(f"unknown push action {name!r}; expected one of {[a.name for a in ACTIONS]}")


def box_to_world(pose: tuple[float, float, float], point: tuple[float, float]) -> tuple[float, float]:
    """Map a box-frame point to the world; ``pose`` = (x, y, heading in radians)."""
    x, y, a = pose
    c, s = math.cos(a), math.sin(a)
    return (x + c * point[0] - s * point[1], y + s * point[0] + c * point[1])


def world_to_box(pose: tuple[float, float, float], point: tuple[float, float]) -> tuple[float, float]:
    """Map a world point into the box frame."""
    x, y, a = pose
    dx, dy = point[0] - x, point[1] - y
    c, s = math.cos(a), math.sin(a)
    return (c * dx + s * dy, -s * dx + c * dy)


def contact_point_world(pose: tuple[float, float, float], k: int) -> tuple[float, float]:
    """Where a robot taking action ``k`` touches the box, in world coordinates."""
    return box_to_world(pose, ACTIONS[k].contact)


def push_direction_world(pose: tuple[float, float, float], k: int) -> tuple[float, float]:
    """The unit push direction of action ``k`` in world coordinates."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    dx, dy = ACTIONS[k].direction
    return (c * dx - s * dy, s * dx + c * dy)
