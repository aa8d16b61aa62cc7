"""What wakes a sleeping robot thread (thesis Appendix: ``becomeWaiting`` ends on ``awakeMe``
or a ``receiveRobotActionList``), as typed events, and the exception that ends its run."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Callable

from protocol.models import ActionList, RobotStatus, StepEvent

__all__ = ["WakeUp", "ListArrived", "StepArrived", "TeammateStatus", "EnvGone", "StopRequested", "InboxEvent",
           "WAKE_UP", "ENV_GONE", "STOP_REQUESTED", "Stopped", "Inbox"]


@dataclass(frozen=True)
class WakeUp:
    """``awakeMe``: carries nothing; the robot asks the env where the round stands."""


@dataclass(frozen=True)
class ListArrived:
    """``receiveRobotActionList``: the actions of the robots before this one (sequential SQKF)."""

    actions: ActionList


@dataclass(frozen=True)
class StepArrived:
    """The env's step event after a box response: the step's ``awakeAllRobots``."""

    event: StepEvent


@dataclass(frozen=True)
class TeammateStatus:
    """A teammate came or went, so a waiting robot re-forms the sequence."""

    status: RobotStatus


@dataclass(frozen=True)
class EnvGone:
    """The env's liveliness token went away mid-round."""


@dataclass(frozen=True)
class StopRequested:
    """SIGTERM, a lost serial link or ``close``: end the run."""


InboxEvent = WakeUp | ListArrived | StepArrived | TeammateStatus | EnvGone | StopRequested
WAKE_UP, ENV_GONE, STOP_REQUESTED = WakeUp(), EnvGone(), StopRequested()


class Stopped(Exception):
    """The robot was told to stop; its run ends cleanly (not an error, and not an `OSError`
    as the builtin `InterruptedError` is, which the command line reports as one)."""


class Inbox:
    """The robot thread's inbox and its sleeping flag (``becomeWaiting`` / ``amSleeping``). The
    robot's handlers put into it and its protocol takes from it, both under the robot's
    executor, so nothing here needs a lock; ``on_put`` lets the protocol's driver go on from
    an event where it was put (`robot_agent.driver`)."""

    def __init__(self) -> None:
        self._events: deque[InboxEvent] = deque()
        self.sleeping = False
        self.on_put: Callable[[], None] | None = None

    def put(self, event: InboxEvent) -> None:
        self._events.append(event)
        if self.on_put is not None:
            self.on_put()

    def head(self) -> InboxEvent | None:
        """The event `take` would return, left in place."""
        return self._events[0] if self._events else None

    def take(self) -> InboxEvent | None:
        """The oldest event, or None if there is none."""
        return self._events.popleft() if self._events else None

    def empty(self) -> bool:
        return not self._events

    def drain(self) -> None:
        """Drop what is queued (it belongs to an old env or an old team); a stop among it raises `Stopped`."""
        events, self._events = self._events, deque()
        if any(isinstance(e, StopRequested) for e in events):
            raise Stopped
