"""What wakes a sleeping robot thread (thesis Appendix: ``becomeWaiting`` ends on ``awakeMe``
or a ``receiveRobotActionList``), as typed events, and the exception that ends its run."""

from __future__ import annotations

import queue
import threading
from dataclasses import dataclass

from protocol.models import ActionList, RobotStatus, StepEvent

__all__ = ["WakeUp", "ListArrived", "ListHandled", "StepArrived", "TeammateStatus", "EnvGone", "StopRequested", "InboxEvent",
           "WAKE_UP", "ENV_GONE", "STOP_REQUESTED", "Stopped", "Inbox"]


@dataclass(frozen=True)
class WakeUp:
    """``awakeMe``: carries nothing; the robot asks the env where the round stands."""


@dataclass(frozen=True)
class ListArrived:
    """``receiveRobotActionList``: the actions of the robots before this one (sequential SQKF)."""

    actions: ActionList


@dataclass(frozen=True)
class ListHandled:
    """The action list came while this robot waited for it, and the receiving thread already
    chose, handed the list on and reported (`robot_agent.sequence.Express`)."""

    step: int
    action: int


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


InboxEvent = WakeUp | ListArrived | ListHandled | StepArrived | TeammateStatus | EnvGone | StopRequested
WAKE_UP, ENV_GONE, STOP_REQUESTED = WakeUp(), EnvGone(), StopRequested()


class Stopped(Exception):
    """The robot was told to stop; its run ends cleanly (not an error, and not an `OSError`
    as the builtin `InterruptedError` is, which the command line reports as one)."""


class Inbox:
    """The robot thread's inbox and its sleeping flag (``becomeWaiting`` / ``amSleeping``):
    RPC handlers and subscriptions put, only the robot thread takes."""

    def __init__(self) -> None:
        self._queue: queue.SimpleQueue[InboxEvent] = queue.SimpleQueue()  # lock-light: on the RPC path
        self._sleeping = threading.Event()

    def put(self, event: InboxEvent) -> None:
        self._queue.put(event)

    def wait(self, timeout: float) -> InboxEvent | None:
        """Sleep until an event comes or ``timeout`` seconds pass (None)."""
        self._sleeping.set()
        try:
            return self._queue.get(timeout=timeout)
        except queue.Empty:
            return None
        finally:
            self._sleeping.clear()

    @property
    def sleeping(self) -> bool:
        return self._sleeping.is_set()

    def empty(self) -> bool:
        return self._queue.empty()

    def drain(self) -> None:
        """Drop what is queued (it belongs to an old env or an old team); a stop among it raises `Stopped`."""
        while True:
            try:
                if isinstance(self._queue.get_nowait(), StopRequested):
                    raise Stopped
            except queue.Empty:
                return
