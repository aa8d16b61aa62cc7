"""The physical system's action policy (thesis §6.4): changing pushing positions is slow
and costly on real robots, so a robot keeps the action it took in the previous step
unless the reward earned there fell below a threshold; only then does its learner choose.
It wraps any learner; learning itself is unchanged."""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from learning.learners.base import Learner

__all__ = ["KeepUnlessPoorReward"]


class KeepUnlessPoorReward:
    def __init__(self, learner: Learner, threshold: float) -> None:
        self.learner, self.threshold = learner, float(threshold)
        self.last_action: int | None = None
        self.last_reward: float | None = None
        self.kept = 0

    def __getattr__(self, name: str) -> Any:  # kind, sequential, config, position, … of the wrapped learner
        return getattr(self.learner, name)

    def start_round(self) -> None:
        self.last_action = self.last_reward = None
        self.learner.start_round()

    def select(self, state: int, prefix: Sequence[int] = ()) -> int:
        keep = (self.last_action is not None and self.last_reward is not None
                and self.last_reward >= self.threshold and self.last_action not in prefix)
        if keep:
            self.kept += 1
            action = self.last_action
        else:
            action = self.learner.select(state, prefix)
        self.last_action = action
        return int(action)  # type: ignore[arg-type]

    def learn(self, state: int, actions: Sequence[int], reward: float, next_state: int, terminal: bool) -> float:
        self.last_reward = float(reward)
        return self.learner.learn(state, actions, reward, next_state, terminal)

    def arrays(self) -> dict[str, np.ndarray]:
        return self.learner.arrays()

    def load_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        self.learner.load_arrays(arrays)
