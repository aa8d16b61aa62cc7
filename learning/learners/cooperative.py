"""Independent learners with coordination fixes, beyond the thesis (docs/architecture.md §4).

Each keeps one table Q_i(s, a_i) and selects like independent Q (eq 3.6 with random
actions, §3.4.3.5); only the update differs, with δ = r + γ·max Q_i(s′,·) − Q_i(s, a_i):

- hysteretic Q (Matignon, Laurent & Le Fort-Piat, IROS 2007): Q += α·δ if δ ≥ 0, else β·δ
  with β < α, so a teammate's exploration spoils less of what was learned;
- lenient Q (Panait, Sullivan & Luke, AAMAS 2006; Wei & Luke, JMLR 2016): a negative δ
  is applied only with probability 1 − ℓ, ℓ = 1 − exp(−K·T(s, a)), and the temperature
  T(s, a) decays on each visit, so early bad outcomes are forgiven;
- distributed Q (Lauer & Riedmiller, ICML 2000): q(s, a) ← max(q, r + γ·max q(s′,·)),
  optimistic and exact for deterministic cooperative games; the policy changes only
  where the maximum strictly rises;
- independent Q with the Kalman reward filter (an ablation): eq 3.7 on SQKF's filtered
  reward r̂(s) (§4.2.2) instead of the global reward.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from learning.learners.independent import IndependentQ
from learning.learners.entry_filter import filtered, reward_filter

__all__ = ["HystereticQ", "LenientQ", "DistributedQ", "IndependentKalmanQ", "td_error"]


def td_error(table: np.ndarray, s: int, a: int, reward: float, s2: int, gamma: float, terminal: bool) -> float:
    """δ = r + γ·max Q(s′,·) − Q(s, a), with no bootstrap past the goal."""
    target = reward if terminal else reward + gamma * float(table[s2].max())
    return target - float(table[s, a])


class HystereticQ(IndependentQ):
    kind = "hysteretic"

    def learn(self, state: int, actions: Sequence[int], reward: float, next_state: int, terminal: bool) -> float:
        s, s2 = self.check_state(state), self.check_state(next_state, "next_state")
        a = int(actions[self.position])
        cfg = self.config
        delta = td_error(self.table, s, a, float(reward), s2, cfg.discount, bool(terminal))
        self.table[s, a] += (cfg.learning_rate if delta >= 0 else cfg.hysteretic_beta) * delta
        return float(reward)


class LenientQ(IndependentQ):
    kind = "lenient"

    def reset_tables(self) -> None:
        super().reset_tables()
        self.temperature = np.full((self.config.n_states, self.config.n_actions), self.config.lenient_t0)

    def learn(self, state: int, actions: Sequence[int], reward: float, next_state: int, terminal: bool) -> float:
        s, s2 = self.check_state(state), self.check_state(next_state, "next_state")
        a = int(actions[self.position])
        cfg = self.config
        delta = td_error(self.table, s, a, float(reward), s2, cfg.discount, bool(terminal))
        leniency = 1.0 - math.exp(-cfg.lenient_k * float(self.temperature[s, a]))
        if delta >= 0 or self.ops.uniform(self.rng_state) > leniency:
            self.table[s, a] += cfg.learning_rate * delta
        self.temperature[s, a] *= cfg.lenient_decay
        return float(reward)

    def arrays(self) -> dict[str, np.ndarray]:
        return {**super().arrays(), "temperature": self.temperature}

    def load_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        super().load_arrays(arrays)
        self.temperature = self._expect(arrays, "temperature", self.temperature.shape).astype(np.float64).copy()


class DistributedQ(IndependentQ):
    """Optimistic independent learner; acts on its policy π, and explores uniformly at random
    (§3.4.3.5's rate), so that every joint action is tried."""

    kind = "distributed"

    def reset_tables(self) -> None:
        super().reset_tables()
        self.policy = np.full(self.config.n_states, -1, dtype=np.int64)  # −1: no best action yet

    def select(self, state: int, prefix: Sequence[int] = ()) -> int:
        s = self.check_state(state)
        if self.ops.uniform(self.rng_state) < self.config.random_action_probability:
            return self.ops.randint(self.rng_state, self.config.n_actions)  # every joint action gets tried
        if self.policy[s] >= 0:
            return int(self.policy[s])
        return self.ops.iql_select(self.table, s, self.config.tau, 0.0, self.rng_state)

    def greedy(self, state: int) -> int:
        s = self.check_state(state)
        return int(self.policy[s]) if self.policy[s] >= 0 else int(np.argmax(self.table[s]))

    def learn(self, state: int, actions: Sequence[int], reward: float, next_state: int, terminal: bool) -> float:
        s, s2 = self.check_state(state), self.check_state(next_state, "next_state")
        a = int(actions[self.position])
        target = float(reward) if terminal else float(reward) + self.config.discount * float(self.table[s2].max())
        before = float(self.table[s].max())
        if target > self.table[s, a]:
            self.table[s, a] = target
            if target > before or self.policy[s] < 0:  # π changes only where the maximum strictly rises
                self.policy[s] = a
        return float(reward)

    def arrays(self) -> dict[str, np.ndarray]:
        return {**super().arrays(), "policy": self.policy}

    def load_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        super().load_arrays(arrays)
        self.policy = self._expect(arrays, "policy", self.policy.shape).astype(np.int64).copy()


class IndependentKalmanQ(IndependentQ):
    """Ablation: SQKF's reward filter without its sequence. Like SQKF's, the filter is indexed
    by the learner's own Q entry, here (s, aⁱ) (``kalman_index="state"``: by the world state)."""

    kind = "iqkf"

    def reset_tables(self) -> None:
        super().reset_tables()
        self.filter = reward_filter(self.config, self.config.n_actions, self.kernels)

    def learn(self, state: int, actions: Sequence[int], reward: float, next_state: int, terminal: bool) -> float:
        s, s2 = self.check_state(state), self.check_state(next_state, "next_state")
        a = int(actions[self.position])
        used = filtered(self.filter, s, a, float(reward))
        self.ops.q_update(self.table, s, a, used, s2, self.config.learning_rate, self.config.discount, bool(terminal))
        return used

    def arrays(self) -> dict[str, np.ndarray]:
        return {**super().arrays(), **self.filter.saved()}

    def load_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        super().load_arrays(arrays)
        self.filter.restore_saved(arrays)
