"""The arbitrator of the architecture's top level (thesis §2.5, Fig 2.1): the learning unit
decides until the local-minimum detector fires on the box's positions; then the robots
hand their decision rights to the leader, whose planner decides for the team until the
box has escaped (by ``release``: it is nearer the goal than it was when trapped, by
``escape_margin``, or that far from where it was trapped) or ``max_planning_steps`` pass;
then the rights go back to the learners. The switching
arithmetic is `arbitration`'s, shared with the fast trainer."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Callable, Sequence

from learning.planning.arbitration import (A_MODE, A_STEP, PLAN, arbitration_observe, arbitration_reset,
                                              new_arbitration)
from learning.planning.navigation import LocalMinimumDetector

if TYPE_CHECKING:
    from learning.learners.config import LearnerConfig

__all__ = ["PlanArbitrator", "LEARNING", "PLANNING", "arbitrator_for"]

LEARNING, PLANNING = "learning", "planning"


@dataclass
class PlanArbitrator:
    detector: LocalMinimumDetector = field(default_factory=lambda: LocalMinimumDetector(n=3, eps=2.0))
    escape_margin: float = 20.0
    max_planning_steps: int = 400
    release: str = "nearer"
    switches: list[tuple[int, str]] = field(default_factory=list)  # (step, new mode)

    def __post_init__(self) -> None:
        self.state = new_arbitration(self.detector.n, self.detector.eps, self.escape_margin, self.max_planning_steps,
                                     self.release)

    @property
    def mode(self) -> str:
        return PLANNING if self.state[A_MODE] == PLAN else LEARNING

    def observe(self, box: Sequence[float], goal: Sequence[float]) -> str:
        """Take the box's new pose; returns who decides the next step."""
        before = self.mode
        arbitration_observe(self.state, float(box[0]), float(box[1]), float(goal[0]), float(goal[1]))
        if self.mode != before:
            self.switches.append((int(self.state[A_STEP]), self.mode))
        return self.mode

    def start_round(self) -> None:
        """A new box: the learners decide, and positions of the last round are forgotten."""
        arbitration_reset(self.state)

    def decide(self, learned: Callable[[], tuple[int, ...]], planned: Callable[[], tuple[int, ...]]) -> tuple[int, ...]:
        """The joint action of whoever holds the decision rights now."""
        return planned() if self.mode == PLANNING else learned()


def arbitrator_for(config: "LearnerConfig") -> PlanArbitrator:
    """The arbitrator a learner configuration's §2.5 parameters (``plan_*``) describe."""
    return PlanArbitrator(detector=LocalMinimumDetector(n=config.plan_window, eps=config.plan_eps),
                          escape_margin=config.plan_margin, max_planning_steps=config.plan_max_steps,
                          release=config.plan_release)
