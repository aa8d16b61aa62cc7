"""What wakes a sleeping robot thread (thesis Appendix: ``becomeWaiting`` ends on ``awakeMe``
or a ``receiveRobotActionList``), as typed events, and the exception that ends its run."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

from protocol.models import ActionList, RobotStatus, StepEvent
from transport.executor import Executor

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
    robot's handlers put into it and the robot thread takes from it; both run on the robot's
    executor, which the robot thread spins while it waits, so nothing here needs a lock."""

    def __init__(self, executor: Executor) -> None:
        self.executor = executor
        self._events: deque[InboxEvent] = deque()
        self.sleeping = False

    def put(self, event: InboxEvent) -> None:
        self._events.append(event)

    def wait(self, timeout: float) -> InboxEvent | None:
        """Sleep until an event comes or ``timeout`` seconds pass (None), answering calls meanwhile."""
        events = self._events
        if not events:
            self.sleeping = True
            try:
                self.executor.spin_until(lambda: bool(events), timeout)
            finally:
                self.sleeping = False
            if not events:
                return STOP_REQUESTED if self.executor.stopped else None
        return events.popleft()

    def empty(self) -> bool:
        return not self._events

    def drain(self) -> None:
        """Drop what is queued (it belongs to an old env or an old team); a stop among it raises `Stopped`."""
        events, self._events = self._events, deque()
        if any(isinstance(e, StopRequested) for e in events):
            raise Stopped
