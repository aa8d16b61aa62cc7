"""Behaviours as stimulus → response (eq 2.6–2.8), in py_trees' style: configuration in
``__init__``, per-activation `initialise` / `terminate`, and `tick` returning a `Status`.

A behaviour is the 3-tuple (S, R, β): it reacts to stimuli of one kind whose strength
λ exceeds its threshold τ, and its response r = [x, y, θ] (eq 2.7, for a ground robot)
is scaled by its gain g: r′ = g·β(s) (eq 2.8).
"""

from __future__ import annotations

import enum
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Callable, Mapping

__all__ = ["Status", "Stimulus", "Response", "Behaviour", "SRBehaviour", "ZERO"]


class Status(enum.Enum):
    SUCCESS = "success"
    FAILURE = "failure"
    RUNNING = "running"
    INVALID = "invalid"  # not ticked yet, or stopped


@dataclass(frozen=True)
class Stimulus:
    """A stimulus (p, λ): its kind and strength (§2.6.1)."""

    kind: str
    strength: float
    direction: tuple[float, float] = (0.0, 0.0)  # where it comes from, robot frame (unit vector or zero)


@dataclass(frozen=True)
class Response:
    """r = [x, y, θ] (eq 2.7): a desired displacement and heading change."""

    x: float = 0.0
    y: float = 0.0
    theta: float = 0.0

    def __add__(self, other: "Response") -> "Response":
        return Response(self.x + other.x, self.y + other.y, self.theta + other.theta)

    def scaled(self, g: float) -> "Response":
        return Response(g * self.x, g * self.y, g * self.theta)


ZERO = Response()


class Behaviour(ABC):
    """A node with a lifecycle: `tick` sets it up before its first tick, initialises it when it
    was not running, calls `update`, and terminates it when the result is no longer RUNNING
    (py_trees' `setup` and `tick`)."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.status = Status.INVALID
        self._set_up = False

    def setup(self) -> None:
        """Hardware and middleware checks: once, before the first tick (not in ``__init__``)."""

    def initialise(self) -> None:
        """Each time the behaviour becomes active."""

    def terminate(self, new_status: Status) -> None:
        """Each time it stops being active (finished, failed, or pre-empted: INVALID)."""

    @abstractmethod
    def update(self) -> Status: ...

    def tick(self) -> Status:
        if not self._set_up:
            self.setup()
            self._set_up = True
        if self.status != Status.RUNNING:
            self.initialise()
        self.status = self.update()
        if self.status != Status.RUNNING:
            self.terminate(self.status)
        return self.status

    def stop(self, new_status: Status = Status.INVALID) -> None:
        """Pre-empt a running behaviour."""
        if self.status == Status.RUNNING:
            self.terminate(new_status)
        self.status = new_status


class SRBehaviour:
    """A primitive behaviour (S, R, β) with threshold τ and gain g (eq 2.8)."""

    def __init__(self, name: str, kind: str, mapping: Callable[[Stimulus], Response], *, threshold: float = 0.0,
                 gain: float = 1.0) -> None:
        if gain < 0:
            raise ValueError(f"{name}: gain must be >= 0, got {gain}")
        self.name, self.kind, self.mapping = name, kind, mapping
        self.threshold, self.gain = threshold, gain

    def active(self, stimuli: Mapping[str, Stimulus]) -> bool:
        s = stimuli.get(self.kind)
        return s is not None and s.strength > self.threshold

    def respond(self, stimuli: Mapping[str, Stimulus]) -> Response | None:
        """g·β(s) when its stimulus is above threshold, else None (no response)."""
        if not self.active(stimuli):
            return None
        return self.mapping(stimuli[self.kind]).scaled(self.gain)
