"""Whether a layout's box can reach its goal at all, cheaply: a box that gets there carries its
inscribed disc (radius half its width) along, so where even that disc is cut off from the goal,
no push sequence finishes the round. The check errs only one way: a layout it passes may still
trap the box (the box is longer than it is wide), one it fails never had a way."""

from __future__ import annotations

import numpy as np

__all__ = ["disc_reaches"]

_CELL = 5.0  # grid squares; centres within √2·cell/2 of any point of a free disc's path stay free below
_SLACK = 5.0  # the disc checked is this much narrower than the inscribed one, for the grid's sake


def disc_reaches(start: np.ndarray, goal: np.ndarray, obstacles: np.ndarray, radius: float, width: float,
                 height: float) -> bool:
    """Can a disc of ``radius`` − slack move from ``start`` (x, y) to ``goal`` between the circular
    ``obstacles`` (x, y, r) inside the ``width`` × ``height`` world? Flood fill over 5-unit squares,
    8-connected; the squares' centres stand for the disc's."""
    grow = max(radius - _SLACK, 0.0)
    nx, ny = int(np.ceil(width / _CELL)), int(np.ceil(height / _CELL))
    cx, cy = (np.arange(nx) + 0.5) * _CELL, (np.arange(ny) + 0.5) * _CELL
    free = (((cx >= grow) & (cx <= width - grow))[None, :] & ((cy >= grow) & (cy <= height - grow))[:, None])
    for ox, oy, r in np.asarray(obstacles, dtype=np.float64).reshape(-1, 3):
        free &= (cx[None, :] - ox) ** 2 + (cy[:, None] - oy) ** 2 >= (r + grow) ** 2
    sx, sy = min(int(start[0] / _CELL), nx - 1), min(int(start[1] / _CELL), ny - 1)
    gx, gy = min(int(goal[0] / _CELL), nx - 1), min(int(goal[1] / _CELL), ny - 1)
    if not (free[sy, sx] and free[gy, gx]):
        return False
    reached = np.zeros_like(free)
    reached[sy, sx] = True
    while not reached[gy, gx]:
        grown = reached.copy()
        grown[1:, :] |= reached[:-1, :]
        grown[:-1, :] |= reached[1:, :]
        wide = grown.copy()
        wide[:, 1:] |= grown[:, :-1]
        wide[:, :-1] |= grown[:, 1:]  # rows then columns: the 8 neighbours
        wide &= free
        if np.array_equal(wide, reached):
            return False
        reached = wide
    return True
