"""The arbitrator's state machine (thesis §2.5) as functions over one float64 vector, in plain
Python: the robot agent (`arbitrator.PlanArbitrator`) runs them as they are, and the fast
trainer's round loop runs the same source compiled (`learning.compiled.arbitration`), so both
switch between learning and planning by the same arithmetic.

The local-minimum detector keeps the last n + 1 box positions: when the last n all lie
within ε_m of the first, the box is probably trapped. Then the leader plans until the
box is nearer the goal than where it was trapped by ``margin``, or ``max_planning``
steps have passed, and the learners decide again.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["new_arbitration", "detector_observe", "detector_reset", "arbitration_observe", "arbitration_reset",
           "LEARN", "PLAN", "A_MODE", "A_STEP"]

ARB_FIELDS = ("n", "eps", "count", "head", "margin", "max_planning", "mode", "trapped", "planning_steps", "step")
(A_N, A_EPS, A_COUNT, A_HEAD, A_MARGIN, A_MAXP, A_MODE, A_TRAPPED, A_PSTEPS, A_STEP) = range(len(ARB_FIELDS))
_RING = len(ARB_FIELDS)  # then n + 1 (x, y) pairs
LEARN, PLAN = 0, 1


def new_arbitration(n: int = 3, eps: float = 2.0, margin: float = 20.0, max_planning: int = 400) -> np.ndarray:
    """A fresh state: learning, no positions seen. The detector alone uses only n, ε and the ring."""
    if n < 3:
        raise ValueError(f"n: the thesis asks for n >= 3 successive positions, got {n}")
    if eps <= 0:
        raise ValueError(f"eps: must be > 0, got {eps}")
    if max_planning < 1:
        raise ValueError(f"max_planning: must be >= 1, got {max_planning}")
    st = np.zeros(_RING + 2 * (n + 1))
    st[A_N], st[A_EPS], st[A_MARGIN], st[A_MAXP] = n, eps, margin, max_planning
    st[A_TRAPPED] = math.inf
    return st


def detector_observe(st: np.ndarray, x: float, y: float) -> bool:
    """Add a position; True when the last n moves all stayed within ε_m of where they began."""
    size = int(st[A_N]) + 1
    head = int(st[A_HEAD])
    st[_RING + 2 * head], st[_RING + 2 * head + 1] = x, y
    st[A_HEAD] = (head + 1) % size
    count = min(int(st[A_COUNT]) + 1, size)
    st[A_COUNT] = count
    if count < size:
        return False
    oldest = int(st[A_HEAD])  # after the write, the ring's next slot holds the oldest position
    x0, y0 = st[_RING + 2 * oldest], st[_RING + 2 * oldest + 1]
    for k in range(1, size):
        j = (oldest + k) % size
        dx, dy = st[_RING + 2 * j] - x0, st[_RING + 2 * j + 1] - y0
        if math.sqrt(dx * dx + dy * dy) >= st[A_EPS]:
            return False
    return True


def detector_reset(st: np.ndarray) -> None:
    st[A_COUNT] = 0
    st[A_HEAD] = 0


def arbitration_observe(st: np.ndarray, x: float, y: float, gx: float, gy: float) -> int:
    """Take the box's new position; returns who decides the next step (LEARN or PLAN)."""
    st[A_STEP] += 1
    distance = math.sqrt((gx - x) * (gx - x) + (gy - y) * (gy - y))
    if st[A_MODE] == LEARN:
        if detector_observe(st, x, y):
            st[A_MODE] = PLAN
            st[A_TRAPPED] = distance
            st[A_PSTEPS] = 0
    else:
        st[A_PSTEPS] += 1
        if distance < st[A_TRAPPED] - st[A_MARGIN] or st[A_PSTEPS] >= st[A_MAXP]:
            st[A_MODE] = LEARN
            detector_reset(st)
    return int(st[A_MODE])


def arbitration_reset(st: np.ndarray) -> None:
    """A new round: the learners decide, and the detector has seen nothing of this box."""
    st[A_MODE] = LEARN
    st[A_PSTEPS] = 0
    st[A_TRAPPED] = math.inf
    detector_reset(st)
