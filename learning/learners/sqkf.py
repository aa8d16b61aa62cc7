"""Sequential Q-learning with Kalman filtering (SQKF), thesis §4.2.

Robot i (0-based ``position``) sees the actions Ψ already chosen by robots 0..i−1,
chooses among the rest Δ_i = Λ_i − Ψ with eq 4.1 (τ from 0.99, ×0.999 per step), and
keeps Q_i(s, a^1..a^i) over tuples of distinct actions only (`joint.extend_code`). It
learns with eq 4.2 from the Kalman-filtered reward rather than the global one: by default
r̂ of its own entry (s, a^1..a^i) (`entry_filter`), with ``kalman_index="state"`` r̂(s) as
§4.2.2's C_t reads literally (`kalman`).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from learning.learners.base import Learner
from learning.learners.entry_filter import EntryFilter, filtered, reward_filter
from learning.learners.joint import n_prefixes, prefix_code
from learning.learners.kalman import RewardFilter
from learning.learners.pages import sparse_zeros

__all__ = ["SQKF"]


class SQKF(Learner):
    kind = "sqkf"
    sequential = True

    def reset_tables(self) -> None:
        cfg = self.config
        self.width = n_prefixes(self.position + 1, cfg.n_actions)
        self.table = sparse_zeros((cfg.n_states, self.width), cfg.table_dtype)
        self.tau = np.array([cfg.sqkf_tau0])
        self.filter: EntryFilter | RewardFilter | None = (
            reward_filter(cfg, self.width, self.kernels) if cfg.kalman else None)

    def start_round(self) -> None:
        if self.config.sqkf_tau_per_round:
            self.tau[0] = self.config.sqkf_tau0

    def select(self, state: int, prefix: Sequence[int] = ()) -> int:
        s = self.check_state(state)
        if len(prefix) != self.position:
            raise ValueError(f"action_list: robot at position {self.position} needs {self.position} earlier "
                             f"actions, got {len(prefix)}")
        code, taken = prefix_code(prefix, self.config.n_actions)
        return self.ops.sqkf_select(self.table, s, code, taken, self.position, self.config.n_actions,
                                    float(self.tau[0]), self.rng_state)

    def filtered_reward(self, state: int, code: int, reward: float) -> float:
        """The reward eq 4.2 uses for entry (state, code): filtered (§4.2.2), or the global one."""
        return filtered(self.filter, state, code, reward)

    def learn(self, state: int, actions: Sequence[int], reward: float, next_state: int, terminal: bool) -> float:
        s, s2 = self.check_state(state), self.check_state(next_state, "next_state")
        code, _ = prefix_code(actions[: self.position + 1], self.config.n_actions)
        used = self.filtered_reward(s, code, reward)
        self.ops.q_update(self.table, s, code, used, s2, self.config.learning_rate, self.config.discount,
                          bool(terminal))
        self.decay_tau()
        return used

    def decay_tau(self) -> None:
        cfg = self.config
        self.tau[0] = max(self.tau[0] * cfg.sqkf_tau_decay, cfg.sqkf_tau_min)

    def arrays(self) -> dict[str, np.ndarray]:
        out = {"q": self.table, "tau": self.tau, "rng_state": self.rng_state}
        if self.filter is not None:
            out.update(self.filter.saved())
        return out

    def load_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        self.table = self._expect(arrays, "q", self.table.shape).astype(self.table.dtype).copy()
        self.tau = self._expect(arrays, "tau", (1,)).astype(np.float64).copy()
        self.rng_state = self._expect(arrays, "rng_state", (4,)).astype(np.uint64).copy()
        if self.filter is not None:
            self.filter.restore_saved(arrays)


