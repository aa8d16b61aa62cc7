"""Joint-action and action-prefix index arithmetic, compiled (`learning.learners.joint` has the
plain forms and the rules, and the source of the prefix arithmetic)."""

from __future__ import annotations

import numpy as np
from numba import njit

from kernels.jit import compile_together
from learning.learners import joint as _plain

__all__ = ["joint_actions", "extend_code", "untaken_action"]


@njit(cache=True)
def joint_actions(j: int, n_robots: int, n_actions: int, out: np.ndarray) -> None:
    """Inverse of `joint_index`, written into ``out``."""
    for i in range(n_robots - 1, -1, -1):
        out[i] = j % n_actions
        j //= n_actions


# the prefix arithmetic has one source, the plain one, compiled here for the round loop
extend_code, untaken_action = compile_together(_plain, "extend_code", "untaken_action")
