"""The interface every learner presents to a robot agent and to the trainer."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, Sequence

import numpy as np

from kernels.rng_state import new_state
from learning.learners.config import LearnerConfig
from learning.learners.kernels import load_kernels

__all__ = ["Learner"]


class Learner(ABC):
    """One robot's learner: choose given the actions already taken, then learn.

    ``position`` is the robot's place in the sequence (0-based); simultaneous learners
    ignore the prefix they are shown.
    """

    kind: str
    sequential: bool = False

    def __init__(self, config: LearnerConfig, position: int, seed: int | np.random.SeedSequence,
                 kernels: str = "compiled") -> None:
        """``kernels``: the arithmetic it runs (`learning.learners.kernels`): compiled, or the
        ``plain`` one a robot process runs with no compiler loaded; both give the same numbers."""
        if not 0 <= position < config.n_robots:
            raise ValueError(f"position: {position} outside 0..{config.n_robots - 1}")
        self.ops = load_kernels(kernels)
        self.kernels = kernels
        self.config = config
        self.position = position
        self.seed = seed
        self.rng_state = new_state(seed)
        self.reset_tables()

    @abstractmethod
    def reset_tables(self) -> None:
        """Zero every table and schedule (an untrained robot, §4.3)."""

    def start_round(self) -> None:
        """Called when a round starts; learners with per-round schedules reset them here."""

    @abstractmethod
    def select(self, state: int, prefix: Sequence[int] = ()) -> int:
        """Choose this robot's push action in ``state``."""

    @abstractmethod
    def learn(self, state: int, actions: Sequence[int], reward: float, next_state: int, terminal: bool) -> float:
        """Update from one step's global reward; returns the reward actually used."""

    @abstractmethod
    def arrays(self) -> dict[str, np.ndarray]:
        """Everything needed to restore this learner, as named arrays."""

    @abstractmethod
    def load_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        """Restore from `arrays`; raises ValueError naming the mismatched array."""

    def check_state(self, state: int, name: str = "state") -> int:
        if not 0 <= int(state) < self.config.n_states:
            raise ValueError(f"{name}: {state} outside 0..{self.config.n_states - 1}")
        return int(state)

    def describe(self) -> dict[str, Any]:
        return {"kind": self.kind, "position": self.position, **self.config.model_dump()}

    @staticmethod
    def _expect(arrays: dict[str, np.ndarray], name: str, shape: tuple[int, ...]) -> np.ndarray:
        if name not in arrays:
            raise ValueError(f"{name}: missing from the saved learner")
        arr = arrays[name]
        if arr.shape != shape:
            raise ValueError(f"{name}: saved shape {arr.shape} does not match configured {shape}")
        return arr
