"""A team of per-robot `Learner` objects behind the interface the experiment protocol
needs from the compiled trainer's `TeamState` (reset, snapshot/restore, checkpoint
arrays, per-robot export), for learners the compiled loop does not run: hysteretic,
lenient, distributed Q, VDN and independent Q with the filter. They play through the
same `World` one step at a time, as a distributed robot agent does."""

from __future__ import annotations

import numpy as np

from learning.learners import Learner, LearnerConfig, make_team

__all__ = ["LearnerTeam"]


def _copied(arrays: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    return {k: np.array(v, copy=True) for k, v in arrays.items()}


class LearnerTeam:
    def __init__(self, config: LearnerConfig, seed: int) -> None:
        self.config, self.seed = config, seed
        self.learners: list[Learner] = make_team(config, seed)

    def reset(self) -> None:
        """Untrained robots, same seeds."""
        self.learners = make_team(self.config, self.seed)

    def snapshot(self) -> list[dict[str, np.ndarray]]:
        return [_copied(lr.arrays()) for lr in self.learners]

    def restore(self, snap: list[dict[str, np.ndarray]]) -> None:
        for lr, arrays in zip(self.learners, snap):
            lr.load_arrays(_copied(arrays))

    def robot_arrays(self, i: int) -> dict[str, np.ndarray]:
        return _copied(self.learners[i].arrays())

    def checkpoint_arrays(self) -> dict[str, np.ndarray]:
        return {f"r{i}.{k}": v for i, snap in enumerate(self.snapshot()) for k, v in snap.items()}

    def restore_checkpoint(self, arrays: dict[str, np.ndarray]) -> None:
        per: list[dict[str, np.ndarray]] = [{} for _ in self.learners]
        for key, value in arrays.items():
            head, _, name = key.partition(".")
            if head.startswith("r") and head[1:].isdigit() and int(head[1:]) < len(per):
                per[int(head[1:])][name] = value
        self.restore(per)
