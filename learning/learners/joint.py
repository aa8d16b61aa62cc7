"""Index arithmetic for joint actions (team Q, §3.5.1) and for the sequential
action prefixes of SQKF (§4.2.1), where robot i sees only distinct actions."""

from __future__ import annotations

from typing import Sequence

import numpy as np
from numba import njit

from protocol.actions import N_ACTIONS

__all__ = ["joint_index", "joint_actions", "n_prefixes", "prefix_code", "extend_code"]


def joint_index(actions: Sequence[int], n_actions: int = N_ACTIONS) -> int:
    """Joint action (a_1..a_n) → row offset, robot 1 the most significant digit."""
    j = 0
    for a in actions:
        j = j * n_actions + int(a)
    return j


@njit(cache=True)
def joint_actions(j: int, n_robots: int, n_actions: int, out: np.ndarray) -> None:
    """Inverse of `joint_index`, written into ``out``."""
    for i in range(n_robots - 1, -1, -1):
        out[i] = j % n_actions
        j //= n_actions


def n_prefixes(length: int, n_actions: int = N_ACTIONS) -> int:
    """How many ordered tuples of ``length`` distinct actions exist: m!/(m − length)!."""
    if not 0 <= length <= n_actions:
        raise ValueError(f"sequence position {length} needs more than {n_actions} distinct actions")
    count = 1
    for k in range(length):
        count *= n_actions - k
    return count


@njit(cache=True)
def extend_code(code: int, taken_mask: int, action: int, n_actions: int, position: int) -> int:
    """Code of (prefix, action) from the prefix's code: code·(m − position) + rank(action).

    rank is the action's place among those not yet taken, so codes of the tuples with
    ``position + 1`` distinct actions fill 0 .. m!/(m − position − 1)! − 1 exactly.
    """
    rank = 0
    for k in range(action):
        if not (taken_mask >> k) & 1:
            rank += 1
    return code * (n_actions - position) + rank


def prefix_code(actions: Sequence[int], n_actions: int = N_ACTIONS) -> tuple[int, int]:
    """(code, taken-mask) of a tuple of distinct actions; raises on repeats."""
    code = 0
    mask = 0
    for pos, a in enumerate(actions):
        a = int(a)
        if not 0 <= a < n_actions:
            raise ValueError(f"action_list[{pos}]: {a} is not a push action 0..{n_actions - 1}")
        if mask >> a & 1:
            raise ValueError(f"action_list[{pos}]: action {a} already taken by an earlier robot")
        code = extend_code(code, mask, a, n_actions, pos)
        mask |= 1 << a
    return code, mask
