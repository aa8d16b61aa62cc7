"""Search for the box (thesis §3.3.3): with local sensing only, a robot does not know where
the box is, so it wanders: straight ahead, and when it reaches a wall, an obstacle or
another robot it turns to a new random heading. The first robot that sees the box
broadcasts its position and takes the leader role."""

from __future__ import annotations

import math

import numpy as np

from robot_model.control.kinematics import wrap_angle

__all__ = ["Wander"]


class Wander:
    def __init__(self, rng: np.random.Generator, speed: float, turn_rate: float) -> None:
        if speed <= 0 or turn_rate <= 0:
            raise ValueError("speed, turn_rate: must be > 0")
        self.rng, self.speed, self.turn_rate = rng, speed, turn_rate
        self.target: float | None = None  # the heading being turned to after a bump

    def command(self, heading: float, bumped: bool) -> tuple[float, float]:
        """(v, ω): straight on, or turning in place to a fresh random heading after a bump.
        The turn ends within 0.05 rad of the new heading, so turn_rate × the caller's time
        step must stay below about 0.1 rad, or the turn overshoots for ever."""
        if bumped and self.target is None:
            self.target = wrap_angle(heading + math.pi + self.rng.uniform(-math.pi / 2, math.pi / 2))
        if self.target is not None:
            err = wrap_angle(self.target - heading)
            if abs(err) < 0.05:
                self.target = None
            else:
                return 0.0, math.copysign(self.turn_rate, err)
        return self.speed, 0.0
