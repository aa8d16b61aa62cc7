"""Team Q-learning, thesis §3.5.1: a joint table Q(s, a_1..a_n) per robot, greedy joint
action with the modified GLIE exploration of eq 3.19.

Every robot keeps its own copy, seeded identically, so every copy draws the same
exploration numbers and breaks ties the same way: all robots arrive at the same joint
action without talking.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from learning.learners.base import Learner
from learning.learners.joint import joint_index
from learning.learners.pages import sparse_zeros

__all__ = ["TeamQ", "own_action"]


def own_action(joint: int, position: int, n_robots: int, n_actions: int) -> int:
    """Robot ``position``'s digit of a joint-action index (robot 0 most significant)."""
    for _ in range(n_robots - 1 - position):
        joint //= n_actions
    return joint % n_actions


class TeamQ(Learner):
    kind = "team"

    def reset_tables(self) -> None:
        cfg = self.config
        self.n_joint = cfg.n_actions ** cfg.n_robots
        self.table = sparse_zeros((cfg.n_states, self.n_joint), cfg.table_dtype)
        self.visits = np.zeros(cfg.n_states, dtype=np.int64)
        self.last_joint = -1

    def select_joint(self, state: int) -> int:
        """The joint action every robot of the team arrives at in ``state``."""
        s = self.check_state(state)
        self.last_joint = self.ops.teamq_select(self.table, self.visits, s, self.config.c_r, self.config.p_threshold,
                                                self.rng_state)
        return self.last_joint

    def select(self, state: int, prefix: Sequence[int] = ()) -> int:
        joint = self.select_joint(state)
        return own_action(joint, self.position, self.config.n_robots, self.config.n_actions)

    def learn(self, state: int, actions: Sequence[int], reward: float, next_state: int, terminal: bool) -> float:
        s, s2 = self.check_state(state), self.check_state(next_state, "next_state")
        if len(actions) != self.config.n_robots:
            raise ValueError(f"actions: team Q learns from all {self.config.n_robots} actions, got {len(actions)}")
        self.ops.q_update(self.table, s, joint_index(actions, self.config.n_actions), float(reward), s2,
                          self.config.learning_rate, self.config.discount, bool(terminal))
        return float(reward)

    def arrays(self) -> dict[str, np.ndarray]:
        return {"q": self.table, "visits": self.visits, "rng_state": self.rng_state}

    def load_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        self.table = self._expect(arrays, "q", self.table.shape).astype(self.table.dtype).copy()
        self.visits = self._expect(arrays, "visits", self.visits.shape).astype(np.int64).copy()
        self.rng_state = self._expect(arrays, "rng_state", (4,)).astype(np.uint64).copy()
