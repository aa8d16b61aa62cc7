"""The 13-bit environmental state (thesis §3.4.3.1, Fig 3.14/3.15, eq 3.11).

Bits 5-12: the detection disc is cut into 8 sectors of 45° in the box frame; a bit is
set when a detected obstacle's centre lies in that sector (sector k → bit 5 + k, sector
0 starting at the box's +x axis, counter-clockwise). Bits 0-4: INT(θ / 11.25°), θ ∈
[0°, 360°) the direction of the goal in the box frame.
"""

from __future__ import annotations


import numpy as np
from numba import njit

from kernels.geometry import bearing_degrees, obstacle_detected

__all__ = ["N_STATES", "state_code", "goal_bits", "obstacle_bits", "decode_state"]

N_STATES = 1 << 13
_SECTOR = 45.0
_GOAL_BIN = 360.0 / 32.0


@njit(cache=True)
def goal_bits(bx: float, by: float, ba: float, gx: float, gy: float) -> int:
    """Eq 3.11: INT(θ / (360/32)), clamped so a rounding 360.0 stays in bin 31."""
    theta = bearing_degrees(bx, by, ba, gx, gy)
    return min(int(theta / _GOAL_BIN), 31)


@njit(cache=True)
def obstacle_bits(bx: float, by: float, ba: float, radius: float, obstacles: np.ndarray, active: np.ndarray) -> int:
    """The 8-bit sector mask of detected obstacles (already shifted to bits 5-12)."""
    mask = 0
    for j in range(obstacles.shape[0]):
        if not active[j]:
            continue
        ox, oy, r = obstacles[j, 0], obstacles[j, 1], obstacles[j, 2]
        if obstacle_detected(bx, by, radius, ox, oy, r):
            sector = min(int(bearing_degrees(bx, by, ba, ox, oy) / _SECTOR), 7)
            mask |= 1 << (5 + sector)
    return mask


@njit(cache=True)
def state_code(pose: np.ndarray, goal: np.ndarray, obstacles: np.ndarray, active: np.ndarray, radius: float) -> int:
    """The state index 0..8191 for box ``pose`` = (x, y, heading rad)."""
    bx, by, ba = pose[0], pose[1], pose[2]
    return obstacle_bits(bx, by, ba, radius, obstacles, active) | goal_bits(bx, by, ba, goal[0], goal[1])


def decode_state(code: int) -> tuple[tuple[int, ...], int]:
    """Split a state code into (occupied sectors, goal bin), for logs and tests."""
    if not 0 <= code < N_STATES:
        raise ValueError(f"state code {code} outside 0..{N_STATES - 1}")
    sectors = tuple(k for k in range(8) if code >> (5 + k) & 1)
    return sectors, code & 31


def state_of(pose: np.ndarray, goal: np.ndarray, obstacles: np.ndarray, radius: float) -> int:
    """Convenience for callers holding only the present obstacles (no activity mask)."""
    obs = np.ascontiguousarray(obstacles, dtype=np.float64).reshape(-1, 3)
    return int(state_code(np.asarray(pose, dtype=np.float64), np.asarray(goal, dtype=np.float64), obs,
                          np.ones(len(obs), dtype=np.bool_), float(radius)))


