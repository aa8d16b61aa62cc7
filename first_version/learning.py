"""Q-learning over cooperation strategies (thesis §3.3.2.1) and the arbitrator of Fig 3.8.

The Q-table is indexed by the world state of Fig 3.5 (goal-angle bin, 16-bit obstacle
code) and a catalogue of candidate strategies plus sweeping; it is sparse, since 2¹⁶
obstacle codes are mostly never seen. The reward of eq 3.8 is printed D_t − D_{t−1},
which would reward moving away from the goal; we use the progress D_{t−1} − D_t.
The arbitrator takes the learner's choice with probability 0.7 and the GA's with 0.3."""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass, field

import numpy as np

from first_version.ga import Individual

__all__ = ["StrategyQ", "progress_reward", "EvolutionArbitrator", "LEARNED", "EVOLVED"]


def progress_reward(d_before: float, d_after: float) -> float:
    """eq 3.8 as progress towards the goal (see the module docstring)."""
    return d_before - d_after


@dataclass
class StrategyQ:
    catalogue: list[Individual]
    eta: float = 0.8
    gamma: float = 0.9
    tau: float = 0.9
    q: dict[tuple[int, int], np.ndarray] = field(default_factory=dict)

    def values(self, state: tuple[int, int]) -> np.ndarray:
        """The state's row, grown with zeros if candidates joined the catalogue since."""
        row = self.q.get(state)
        if row is None or len(row) < len(self.catalogue):
            grown = np.zeros(len(self.catalogue))
            if row is not None:
                grown[:len(row)] = row
            self.q[state] = row = grown
        return row

    def index(self, candidate: Individual) -> int:
        """The candidate's place in the catalogue, adding it if it is new."""
        if candidate not in self.catalogue:
            self.catalogue.append(candidate)
        return self.catalogue.index(candidate)

    def select(self, state: tuple[int, int], rng: np.random.Generator) -> int:
        """Boltzmann selection (eq 3.6) over the catalogue."""
        v = self.values(state) / self.tau
        p = np.exp(v - v.max())
        return int(rng.choice(len(p), p=p / p.sum()))

    def learn(self, state: tuple[int, int], index: int, reward: float, next_state: tuple[int, int]) -> None:
        """eq 3.7."""
        q = self.values(state)
        q[index] = (1 - self.eta) * q[index] + self.eta * (reward + self.gamma * float(self.values(next_state).max()))


LEARNED, EVOLVED = "learning", "evolution"  # where a strategy came from (`StrategyCommand.source`)


@dataclass
class EvolutionArbitrator:
    """Fig 3.8: the learner's output with probability ``p_learning``, else the GA's."""

    p_learning: float = 0.7
    picks: defaultdict[str, int] = field(default_factory=lambda: defaultdict(int))
    last: str = ""  # where the latest choice came from: LEARNED or EVOLVED

    def choose(self, learned: Individual, evolved: Individual, rng: np.random.Generator) -> Individual:
        self.last = LEARNED if rng.random() < self.p_learning else EVOLVED
        self.picks[self.last] += 1
        return learned if self.last == LEARNED else evolved

    @property
    def share_learning(self) -> float:
        total = sum(self.picks.values())
        return self.picks[LEARNED] / total if total else math.nan
