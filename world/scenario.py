"""Seeded round layouts: box, goal and obstacles drawn from a caller's Generator.

Obstacles never overlap the start box or each other, and keep the goal clear by the
box's half-diagonal (docs/architecture.md §3). That alone does not make every goal
reachable: obstacles may wall the box in. With ``solvable_layouts`` a layout whose box
cannot reach its goal at all (`world.reachability`) is drawn again from the round's own
generator, so no other round's layout changes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from world.config import WorldConfig
from world.dynamics import box_inside_world, box_overlaps_circle
from world.reachability import disc_reaches

__all__ = ["Layout", "generate_layout", "LayoutError", "TRAP_BOX", "TRAP_GOAL", "TRAP_CUP"]

_MAX_TRIES = 10_000

# Fig 2.3's situation, a constructed layout (`fixed_layout`) for the arbitrator and the planner: a cup
# of obstacles between the box and the goal, open away from it, where pushing for reward alone stalls
TRAP_BOX, TRAP_GOAL = (300.0, 350.0, 0.0), (800.0, 350.0)
TRAP_CUP = [(300 + 130 * math.cos(math.radians(a)), 350 + 130 * math.sin(math.radians(a)), 20.0)
            for a in range(-90, 91, 18)]


class LayoutError(RuntimeError):
    """The configuration leaves no room for a valid layout."""


@dataclass(frozen=True)
class Layout:
    """One round's start: box pose (x, y, heading rad), goal (x, y), obstacles (x, y, r)."""

    box: np.ndarray
    goal: np.ndarray
    obstacles: np.ndarray
    removable: np.ndarray


_SOLVABLE_TRIES = 100


def generate_layout(cfg: WorldConfig, rng: np.random.Generator) -> Layout:
    """Draw a valid layout (with ``solvable_layouts``, one whose goal the box can reach); raises
    `LayoutError` if none is found in bounded tries."""
    for _ in range(_SOLVABLE_TRIES):
        layout = _draw_layout(cfg, rng)
        if not cfg.solvable_layouts or disc_reaches(layout.box[:2], layout.goal, layout.obstacles,
                                                    min(cfg.box_length, cfg.box_width) / 2, cfg.width, cfg.height):
            return layout
    raise LayoutError(f"solvable_layouts: no layout of {_SOLVABLE_TRIES} let the box reach its goal")


def _draw_layout(cfg: WorldConfig, rng: np.random.Generator) -> Layout:
    hl, hw = cfg.box_length / 2, cfg.box_width / 2
    clearance = math.hypot(hl, hw)
    for _ in range(_MAX_TRIES):
        heading = float(rng.uniform(0.0, 2 * math.pi)) if cfg.random_heading else 0.0
        bx = float(rng.uniform(clearance, cfg.width - clearance))
        by = float(rng.uniform(clearance, cfg.height - clearance))
        if box_inside_world(bx, by, heading, hl, hw, cfg.width, cfg.height):
            break
    else:  # pragma: no cover - the world is validated to fit the box
        raise LayoutError("no start pose fits the box inside the world")
    margin = cfg.goal_tolerance
    for _ in range(_MAX_TRIES):
        gx = float(rng.uniform(clearance, cfg.width - clearance))
        gy = float(rng.uniform(clearance, cfg.height - clearance))
        if math.hypot(gx - bx, gy - by) >= max(cfg.min_goal_distance, margin):
            break
    else:
        raise LayoutError(f"min_goal_distance={cfg.min_goal_distance} leaves no room for a goal")
    obstacles = np.zeros((cfg.n_obstacles, 3), dtype=np.float64)
    placed = 0
    tries = 0
    while placed < cfg.n_obstacles:
        tries += 1
        if tries > _MAX_TRIES * max(1, cfg.n_obstacles):
            raise LayoutError(f"n_obstacles={cfg.n_obstacles}: cannot place them without overlap")
        r = float(rng.uniform(cfg.obstacle_radius_min, cfg.obstacle_radius_max))
        ox = float(rng.uniform(r, cfg.width - r))
        oy = float(rng.uniform(r, cfg.height - r))
        if box_overlaps_circle(bx, by, heading, hl + 2 * cfg.robot_radius, hw + 2 * cfg.robot_radius, ox, oy, r):
            continue
        if math.hypot(ox - gx, oy - gy) < r + clearance:
            continue
        if placed and np.any(np.hypot(obstacles[:placed, 0] - ox, obstacles[:placed, 1] - oy) < obstacles[:placed, 2] + r):
            continue
        obstacles[placed] = (ox, oy, r)
        placed += 1
    removable = rng.random(cfg.n_obstacles) < cfg.removable_fraction
    return Layout(np.array([bx, by, heading]), np.array([gx, gy]), obstacles, removable)
