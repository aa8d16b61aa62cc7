"""The leader's escape search (thesis §2.4.2, §2.5): best-first over box poses, each step one
of the team's joint pushes through the kinematic box model (eq 3.12–3.14, the exact
rectangle against the sensed obstacles and the walls), to a pose at most ``target``
from the goal in a straight line, or at most ``path_target`` from it by the guide's path.

The search is guided by a numerical navigation function (`wavefront`): the path distance
to the goal over a grid of the local environment, obstacles grown by the box's smallest
half-extent. Like the navigation potential of eq 2.5 it has a single minimum, at the
goal, so it leads out of a cup (Fig 2.3) instead of into its bottom; unlike φ it is
cheap for any obstacle set. The heuristic is that distance ÷ the longest translation a
step can make, weighted by ``weight`` ≥ 1 (weighted A*). Poses in one cell (``cell``
units × ``cell_rad``) are merged.
"""

from __future__ import annotations

import heapq
import math

import numpy as np
from numba import njit, types
from numba.typed import Dict

from world.kernel import S_DISTANCE, S_MOVED, STEP_SIZE, step_box

__all__ = ["escape_search", "wavefront"]


@njit(cache=True)
def wavefront(goal: np.ndarray, obstacles: np.ndarray, grow: float, width: float, height: float,
              cell: float) -> np.ndarray:
    """Path distance to ``goal`` over an 8-connected grid of ``cell``-sized squares (Dijkstra);
    inf where a square's centre is within r + ``grow`` of an obstacle or ``grow`` of a wall,
    or cut off from the goal."""
    nx = int(math.ceil(width / cell))
    ny = int(math.ceil(height / cell))
    blocked = np.zeros((ny, nx), dtype=np.bool_)
    edge = int(math.ceil(grow / cell)) + 1
    for iy in range(ny):  # the walls: only the squares of a band along each side can be too close
        cy = (iy + 0.5) * cell
        for ix in range(nx):
            if edge <= ix < nx - edge and edge <= iy < ny - edge:
                continue
            cx = (ix + 0.5) * cell
            if cx < grow or cy < grow or cx > width - grow or cy > height - grow:
                blocked[iy, ix] = True
    for j in range(obstacles.shape[0]):  # each obstacle: only the squares of its bounding box
        ox, oy, reach = obstacles[j, 0], obstacles[j, 1], obstacles[j, 2] + grow
        for iy in range(max(int((oy - reach) / cell), 0), min(int((oy + reach) / cell) + 1, ny)):
            cy = (iy + 0.5) * cell
            for ix in range(max(int((ox - reach) / cell), 0), min(int((ox + reach) / cell) + 1, nx)):
                if math.hypot((ix + 0.5) * cell - ox, cy - oy) < reach:
                    blocked[iy, ix] = True
    dist = np.full((ny, nx), np.inf)
    gx = min(max(int(goal[0] / cell), 0), nx - 1)
    gy = min(max(int(goal[1] / cell), 0), ny - 1)
    dist[gy, gx] = 0.0
    heap = [(0.0, gy, gx)]
    diag = math.sqrt(2.0) * cell
    while len(heap) > 0:
        d, iy, ix = heapq.heappop(heap)
        if d > dist[iy, ix]:
            continue
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                if dx == 0 and dy == 0:
                    continue
                jy, jx = iy + dy, ix + dx
                if jy < 0 or jx < 0 or jy >= ny or jx >= nx or blocked[jy, jx]:
                    continue
                nd = d + (diag if dx != 0 and dy != 0 else cell)
                if nd < dist[jy, jx]:
                    dist[jy, jx] = nd
                    heapq.heappush(heap, (nd, jy, jx))
    return dist


@njit(cache=True)
def _guide(field: np.ndarray, cell: float, x: float, y: float, fallback: float) -> float:
    """The wavefront's distance at (x, y); ``fallback`` where it is inf (a grown square the exact
    rectangle may still fit into, turned the right way)."""
    ix = min(max(int(x / cell), 0), field.shape[1] - 1)
    iy = min(max(int(y / cell), 0), field.shape[0] - 1)
    d = field[iy, ix]
    return d if d < np.inf else fallback


@njit(cache=True)
def _key(p: np.ndarray, cell: float, cell_rad: float) -> int:
    ix = int(math.floor(p[0] / cell))
    iy = int(math.floor(p[1] / cell))
    it = int(math.floor((p[2] % (2.0 * math.pi)) / cell_rad))
    return (it * 65536 + iy + 32768) * 65536 + ix + 32768


@njit(cache=True)
def escape_search(start: np.ndarray, goal: np.ndarray, target: float, obstacles: np.ndarray, active: np.ndarray,
                  moves: np.ndarray, forces: np.ndarray, contacts: np.ndarray, directions: np.ndarray,
                  params: np.ndarray, reach: float, weight: float, cell: float, cell_rad: float, max_nodes: int,
                  field: np.ndarray, field_cell: float, path: np.ndarray, path_target: float = -1.0) -> int:
    """Write the move indices of a path into ``path``; returns its length (0: already there).
    A pose also ends the search when the guide's path distance from it is at most
    ``path_target`` (negative: never).
    When no pose within ``target`` is found in ``max_nodes`` poses, the path leads to the
    searched pose the guide rates best, so a search that runs out still makes headway;
    −1 when that is the start itself (or ``path`` is too short). ``field`` is the
    `wavefront` that guides the search."""
    if math.hypot(start[0] - goal[0], start[1] - goal[1]) <= target:
        return 0
    seen = Dict.empty(key_type=types.int64, value_type=types.boolean)
    poses = np.empty((max_nodes, 3))
    parent = np.empty(max_nodes, dtype=np.int64)
    via = np.empty(max_nodes, dtype=np.int64)
    depth = np.empty(max_nodes, dtype=np.int64)
    poses[0] = start
    parent[0] = -1
    depth[0] = 0
    seen[_key(start, cell, cell_rad)] = True
    n_nodes = 1
    far = 2.0 * (field.shape[0] + field.shape[1]) * field_cell
    best, best_h = 0, _guide(field, field_cell, start[0], start[1], far)
    heap = [(weight * best_h / reach, 0, 0)]
    out = np.empty(STEP_SIZE)
    p = np.empty(3)
    found = -1
    while len(heap) > 0 and found < 0:
        _, _, i = heapq.heappop(heap)
        for m in range(moves.shape[0]):
            p[:] = poses[i]
            step_box(p, obstacles, active, goal, moves[m], forces, contacts, directions, params, out)
            if out[S_MOVED] == 0.0:
                continue  # blocked: the box would not move
            k = _key(p, cell, cell_rad)
            if k in seen:
                continue
            if n_nodes == max_nodes:
                break
            seen[k] = True
            poses[n_nodes] = p
            parent[n_nodes] = i
            via[n_nodes] = m
            depth[n_nodes] = depth[i] + 1
            guide = _guide(field, field_cell, p[0], p[1], far)
            if out[S_DISTANCE] <= target or guide <= path_target:
                found = n_nodes
                break
            if guide < best_h:
                best, best_h = n_nodes, guide
            heapq.heappush(heap, (depth[n_nodes] + weight * guide / reach, -depth[n_nodes], n_nodes))
            n_nodes += 1
        if n_nodes == max_nodes:
            break
    if found < 0:
        found = best
    if found == 0:
        return -1
    length = depth[found]
    if length > path.shape[0]:
        return -1
    j = found
    for k in range(length - 1, -1, -1):
        path[k] = via[j]
        j = parent[j]
    return length
