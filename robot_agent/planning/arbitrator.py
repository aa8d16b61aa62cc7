"""The arbitrator of the architecture's top level (thesis §2.5, Fig 2.1): the learning unit
decides until the local-minimum detector fires on the box's positions; then the robots
hand their decision rights to the leader, whose planner decides for the team until the
box has escaped (it is nearer the goal than it was when trapped, by ``escape_margin``)
or ``max_planning_steps`` pass; then the rights go back to the learners."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Sequence

from robot_agent.planning.navigation import LocalMinimumDetector

__all__ = ["Arbitrator", "LEARNING", "PLANNING"]

LEARNING, PLANNING = "learning", "planning"


@dataclass
class Arbitrator:
    detector: LocalMinimumDetector = field(default_factory=lambda: LocalMinimumDetector(n=3, eps=2.0))
    escape_margin: float = 20.0
    max_planning_steps: int = 400
    mode: str = LEARNING
    switches: list[tuple[int, str]] = field(default_factory=list)  # (step, new mode)
    _trapped_distance: float = math.inf
    _planning_steps: int = 0
    _step: int = 0

    def observe(self, box: Sequence[float], goal: Sequence[float]) -> str:
        """Take the box's new pose; returns who decides the next step."""
        self._step += 1
        distance = math.hypot(goal[0] - box[0], goal[1] - box[1])
        if self.mode == LEARNING:
            if self.detector.observe((box[0], box[1])):
                self._switch(PLANNING)
                self._trapped_distance, self._planning_steps = distance, 0
        else:
            self._planning_steps += 1
            if distance < self._trapped_distance - self.escape_margin or \
                    self._planning_steps >= self.max_planning_steps:
                self._switch(LEARNING)
                self.detector.reset()
        return self.mode

    def _switch(self, mode: str) -> None:
        self.mode = mode
        self.switches.append((self._step, mode))

    def decide(self, learned: Callable[[], tuple[int, ...]], planned: Callable[[], tuple[int, ...]]) -> tuple[int, ...]:
        """The joint action of whoever holds the decision rights now."""
        return planned() if self.mode == PLANNING else learned()
