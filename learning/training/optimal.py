"""How many steps a round needs at best: A* over box poses with the world's own kinematic
step (`world.kernel.step_box`, eq 3.12–3.14) and every joint push of the team
(issue #10 item 3). It gives the learned policies an absolute yardstick ("steps ÷
optimal"), which the thesis's comparisons between learners lack.

Every step costs 1. The heuristic, (distance to goal − tolerance) ÷ the longest possible
translation per step, never overestimates, so A* is exact on its search graph. That graph
merges poses that fall in the same cell (``cell`` world units × ``cell_deg`` degrees), so
the result is exact up to that discretisation. Obstacles are held as they are at the
round's start: with dynamic obstacles (§3.4.4) a removable one may vanish and let a
learner beat the bound. Joint pushes with the same net force and torque are one move.
"""

from __future__ import annotations

import hashlib
import heapq
import itertools
import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Callable

import numpy as np
from numba import njit

from world.dynamics import net_push
from world.kernel import P_CF, P_HEIGHT, P_TOL, P_WIDTH, S_DISTANCE, S_MOVED, S_REACHED, STEP_SIZE, step_box
from world.kinematic import World

if TYPE_CHECKING:
    from world.config import WorldConfig

__all__ = ["optimal_steps", "joint_moves", "layout_bounds"]


def joint_moves(forces: np.ndarray, contacts: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """One joint action per distinct (net force, torque): rows of n push indices."""
    n, k = len(forces), len(directions)
    if k ** n > 10 ** 6:
        raise ValueError(f"n_robots: {n} robots with {k} pushes each are {k ** n} joint actions; the bound "
                         "enumerates them (at most 10^6)")
    seen: dict[tuple[float, float, float], tuple[int, ...]] = {}
    for joint in itertools.product(range(k), repeat=n):
        fx, fy, tq = net_push(np.array(joint, dtype=np.int64), forces, contacts, directions)
        seen.setdefault((round(fx, 9), round(fy, 9), round(tq, 9)), joint)
    return np.array(sorted(seen.values()), dtype=np.int64).reshape(-1, n)


@njit(cache=True)
def _cell(p: np.ndarray, cell: float, cell_rad: float, nx: int, ny: int, nth: int) -> int:
    ix = min(max(int(p[0] / cell), 0), nx - 1)
    iy = min(max(int(p[1] / cell), 0), ny - 1)
    th = p[2] % (2.0 * math.pi)
    it = min(int(th / cell_rad), nth - 1)
    return (it * ny + iy) * nx + ix


@njit(cache=True)
def _astar(start: np.ndarray, goal: np.ndarray, obstacles: np.ndarray, active: np.ndarray, moves: np.ndarray,
           forces: np.ndarray, contacts: np.ndarray, directions: np.ndarray, params: np.ndarray, reach: float,
           cell: float, cell_rad: float, max_nodes: int) -> tuple[int, int]:
    """(fewest steps or −1, nodes expanded)."""
    tol = params[P_TOL]
    if math.hypot(start[0] - goal[0], start[1] - goal[1]) <= tol:
        return 0, 0
    nx = int(params[P_WIDTH] / cell) + 1
    ny = int(params[P_HEIGHT] / cell) + 1
    nth = int(2.0 * math.pi / cell_rad) + 1
    seen = np.zeros(nx * ny * nth, dtype=np.uint8)
    poses = np.empty((max_nodes, 3))
    depth = np.empty(max_nodes, dtype=np.int64)
    poses[0] = start
    depth[0] = 0
    seen[_cell(start, cell, cell_rad, nx, ny, nth)] = 1
    n_nodes = 1
    h0 = max(math.hypot(start[0] - goal[0], start[1] - goal[1]) - tol, 0.0) / reach
    heap = [(h0, 0, 0)]
    out = np.empty(STEP_SIZE)
    p = np.empty(3)
    expanded = 0
    while len(heap) > 0:
        _, _, i = heapq.heappop(heap)
        expanded += 1
        g = depth[i] + 1
        for m in range(moves.shape[0]):
            p[:] = poses[i]
            step_box(p, obstacles, active, goal, moves[m], forces, contacts, directions, params, out)
            if out[S_MOVED] == 0.0:
                continue  # blocked: the box did not move
            if out[S_REACHED] > 0.0:
                return g, expanded
            c = _cell(p, cell, cell_rad, nx, ny, nth)
            if seen[c]:
                continue
            seen[c] = 1
            if n_nodes == max_nodes:
                return -1, expanded
            poses[n_nodes] = p
            depth[n_nodes] = g
            h = max(out[S_DISTANCE] - tol, 0.0) / reach
            heapq.heappush(heap, (g + h, -g, n_nodes))  # ties: the deeper node first
            n_nodes += 1
    return -1, expanded


def optimal_steps(world: World, cell: float = 2.0, cell_deg: float = 3.0, max_nodes: int = 4_000_000) -> int | None:
    """The fewest steps from the world's current box pose to its goal (None: unreachable, or
    more than ``max_nodes`` poses searched), with the current obstacles held fixed."""
    if cell <= 0 or cell_deg <= 0:
        raise ValueError(f"cell, cell_deg: must be > 0, got {cell}, {cell_deg}")
    moves = joint_moves(world.forces, world.contacts, world.directions)
    reach = max(math.hypot(*net_push(m, world.forces, world.contacts, world.directions)[:2]) for m in moves)
    reach *= float(world.params[P_CF])
    if reach <= 0:
        return None
    steps, _ = _astar(world.pose.astype(np.float64).copy(), world.goal.astype(np.float64).copy(),
                      np.ascontiguousarray(world.obstacles, dtype=np.float64), world.active.copy(), moves,
                      world.forces, world.contacts, world.directions, world.params, reach, float(cell),
                      math.radians(cell_deg), int(max_nodes))
    return None if steps < 0 else int(steps)


SAVE_EVERY = 10  # new bounds between writes of the cache: a search killed mid-way loses fewer than these


def layout_bounds(config: "WorldConfig", seed: int, rounds: int, cache: Path | None = None,
                  progress: Callable[[int], None] | None = None) -> list[int | None]:
    """The bound for rounds 0..rounds−1 of ``seed`` (the layouts an evaluation phase plays),
    cached in ``cache`` (JSON, keyed by the world configuration and seed) when given. The cache
    is written every `SAVE_EVERY` new bounds and as the search ends or is stopped, so a run
    stopped after minutes of searching goes on from where it was."""
    from transport.files import atomic_write_bytes

    key = hashlib.sha256(json.dumps({"world": config.model_dump(), "seed": seed}, sort_keys=True).encode()).hexdigest()
    store: dict[str, dict[str, int | None]] = {}
    if cache is not None and Path(cache).exists():
        try:
            store = json.loads(Path(cache).read_text())
        except (OSError, ValueError):
            store = {}  # a damaged cache is only a cache: recompute
    known = store.setdefault(key, {})
    world = World(config)
    world.seed_rounds(seed)
    out: list[int | None] = []
    unsaved = 0

    def save() -> None:
        if cache is not None and unsaved:
            atomic_write_bytes(Path(cache), json.dumps(store).encode())

    try:
        for r in range(rounds):
            world.reset()
            if str(r) not in known:
                known[str(r)] = optimal_steps(world)
                unsaved += 1
                if unsaved >= SAVE_EVERY:
                    save()
                    unsaved = 0
            out.append(known[str(r)])
            if progress is not None:
                progress(1)
    finally:
        save()
    return out
