"""The arbitrator's state machine (thesis §2.5) as functions over one float64 vector, in plain
Python: the robot agent (`arbitrator.PlanArbitrator`) runs them as they are, and the fast
trainer's round loop runs the same source compiled (`learning.compiled.arbitration`), so both
switch between learning and planning by the same arithmetic.

The local-minimum detector keeps the last n + 1 box positions: when the last n all lie
within ε_m of the first, the box is probably trapped. Then the leader plans until the
robots are "away from the local minimum" (§2.5), or ``max_planning`` steps have passed, and
the learners decide again. §2.5 does not say what away is; two readings (``release``):

* ``NEARER`` (the default): the box is nearer the goal than where it was trapped by ``margin``;
* ``AWAY``: the box is ``margin`` from where it was trapped, in any direction.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["new_arbitration", "detector_observe", "detector_reset", "arbitration_observe", "arbitration_reset",
           "LEARN", "PLAN", "A_MODE", "A_STEP", "RELEASES"]

ARB_FIELDS = ("n", "eps", "count", "head", "margin", "max_planning", "mode", "trapped", "planning_steps", "step",
              "release", "trapped_x", "trapped_y")
(A_N, A_EPS, A_COUNT, A_HEAD, A_MARGIN, A_MAXP, A_MODE, A_TRAPPED, A_PSTEPS, A_STEP, A_RELEASE, A_TX,
 A_TY) = range(len(ARB_FIELDS))
_RING = len(ARB_FIELDS)  # then n + 1 (x, y) pairs
LEARN, PLAN = 0, 1
NEARER, AWAY = 0, 1
RELEASES = {"nearer": NEARER, "away": AWAY}  # `LearnerConfig.plan_release` → its code


def new_arbitration(n: int = 3, eps: float = 2.0, margin: float = 20.0, max_planning: int = 400,
                    release: str = "nearer") -> np.ndarray:
    """A fresh state: learning, no positions seen. The detector alone uses only n, ε and the ring."""
    if n < 3:
        raise ValueError(f"n: the thesis asks for n >= 3 successive positions, got {n}")
    if eps <= 0:
        raise ValueError(f"eps: must be > 0, got {eps}")
    if margin < 0:
        raise ValueError(f"margin: must be >= 0, got {margin}")
    if max_planning < 1:
        raise ValueError(f"max_planning: must be >= 1, got {max_planning}")
    if release not in RELEASES:
        raise ValueError(f"release: {release!r} is not one of {', '.join(RELEASES)}")
    st = np.zeros(_RING + 2 * (n + 1))
    st[A_N], st[A_EPS], st[A_MARGIN], st[A_MAXP], st[A_RELEASE] = n, eps, margin, max_planning, RELEASES[release]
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
            st[A_TRAPPED], st[A_TX], st[A_TY] = distance, x, y
            st[A_PSTEPS] = 0
    else:
        st[A_PSTEPS] += 1
        if st[A_RELEASE] == AWAY:
            dx, dy = x - st[A_TX], y - st[A_TY]
            escaped = math.sqrt(dx * dx + dy * dy) >= st[A_MARGIN]
        else:
            escaped = distance < st[A_TRAPPED] - st[A_MARGIN]
        if escaped or st[A_PSTEPS] >= st[A_MAXP]:
            st[A_MODE] = LEARN
            detector_reset(st)
    return int(st[A_MODE])


def arbitration_reset(st: np.ndarray) -> None:
    """A new round: the learners decide, and the detector has seen nothing of this box."""
    st[A_MODE] = LEARN
    st[A_PSTEPS] = 0
    st[A_TRAPPED] = math.inf
    detector_reset(st)
