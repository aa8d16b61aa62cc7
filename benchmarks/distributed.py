"""Distributed steps per second: the env and each robot as its own process, measured
from the env's own event times (read once at the end, so nothing polls beside the
system under test)."""

from __future__ import annotations

from typing import Sequence

from sqkf.harness import LocalSystem

__all__ = ["steps_per_second"]


def steps_per_second(n_robots: int, learner: str, rounds: int, max_steps: int, warmup: int,
                     observers: Sequence[Sequence[str]] = (), robot_args: Sequence[str] = ()) -> tuple[float, int]:
    """(steady-state steps/s after ``warmup`` steps, steps measured)."""
    with LocalSystem(n_robots, learner=learner, rounds=rounds, max_steps=max_steps, connect_session=False,
                     observers=observers, robot_args=robot_args, quiet=True) as system:
        system.wait_robots(1800)
        times = [row["t"] for row in system.event_rows("StepEvent")]
    warm = times[warmup:]
    rate = (len(warm) - 1) / (warm[-1] - warm[0]) if len(warm) > 1 else 0.0
    return rate, len(warm)
