"""Independent ("distributed") Q-learning, thesis §3.4.3: one table Q(s, a_i) per robot,
Boltzmann selection (eq 3.6) plus random actions (§3.4.3.5), update eq 3.7."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from learning.learners.base import Learner
from learning.learners.pages import sparse_zeros

__all__ = ["IndependentQ"]


class IndependentQ(Learner):
    kind = "independent"

    def reset_tables(self) -> None:
        self.table = sparse_zeros((self.config.n_states, self.config.n_actions), self.config.table_dtype)

    def select(self, state: int, prefix: Sequence[int] = ()) -> int:
        s = self.check_state(state)
        return self.ops.iql_select(self.table, s, self.config.tau, self.config.random_action_probability,
                                   self.rng_state)

    def learn(self, state: int, actions: Sequence[int], reward: float, next_state: int, terminal: bool) -> float:
        s, s2 = self.check_state(state), self.check_state(next_state, "next_state")
        self.ops.q_update(self.table, s, int(actions[self.position]), float(reward), s2,
                          self.config.learning_rate, self.config.discount, bool(terminal))
        return float(reward)

    def arrays(self) -> dict[str, np.ndarray]:
        return {"q": self.table, "rng_state": self.rng_state}

    def load_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        self.table = self._expect(arrays, "q", self.table.shape).astype(self.table.dtype).copy()
        self.rng_state = self._expect(arrays, "rng_state", (4,)).astype(np.uint64).copy()
