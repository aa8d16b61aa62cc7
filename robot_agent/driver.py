"""The robot's step protocol run where its message lands (docs/architecture.md §6).

The protocol (`RobotAgent`'s rounds) is a generator: where the robot sleeps (thesis
``becomeWaiting``) it yields a `Wait`, and it is resumed with the inbox event that woke it, or
None when the wait timed out. The driver resumes it on whatever thread holds the robot's
executor when the event is put in the inbox: on Zenoh's thread, in the handler of the step
event or the action list, so a step costs no wake-up of the robot thread. A `Wait` names the
events its continuation may run on such a thread (``hot``): those after which the protocol
makes no call and does not block before it waits again. Any other event, and every timeout,
is handed to the robot thread, which spins the executor and resumes the protocol there, as it
would have run on that thread all along. Either way the protocol runs under the executor's
ownership, one piece at a time with the robot's handlers.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from enum import Enum
from typing import Callable, Generator, Generic, TypeVar

from robot_agent.inbox import STOP_REQUESTED, Inbox, InboxEvent
from transport.executor import Executor, Timer

__all__ = ["Wait", "Steps", "ProtocolDriver"]

R = TypeVar("R")


@dataclass(frozen=True)
class Wait:
    """The protocol sleeps until the next inbox event, at most ``timeout`` s. ``hot``: which
    events it may go on from on the thread they landed on."""

    timeout: float
    hot: Callable[[InboxEvent], bool] | None = None


Steps = Generator[Wait, "InboxEvent | None", R]  # the step protocol, as a generator


class _State(Enum):
    IDLE = "idle"
    RUNNING = "running"
    WAITING = "waiting"
    HANDED = "handed"  # woken by an event its robot thread must go on from: queued for it
    DONE = "done"


class ProtocolDriver(Generic[R]):
    """Runs one protocol to its end. ``hot``: may a step go on where its event lands at all (not
    when the continuation calls: the ``rpc`` step messages, or a body that drives for seconds).
    ``tick``: how soon the robot thread looks again at a deadline while the protocol is not
    waiting; while it waits, it looks when the wait's deadline is due."""

    def __init__(self, executor: Executor, inbox: Inbox, *, hot: bool = True, tick: float = 0.05) -> None:
        self.executor, self.inbox, self.hot, self.tick = executor, inbox, hot, tick
        self._state = _State.IDLE
        self._protocol: Steps[R] | None = None
        self._wait: Wait | None = None
        self._deadline = 0.0
        self._due = 0.0  # when the timer looks at the deadline next
        self._result: R | None = None
        self._error: BaseException | None = None
        self._timer: Timer | None = None

    def run(self, protocol: Steps[R]) -> R:
        """On the robot thread: start ``protocol``, spin the executor until it ends, return what
        it returns (or raise what it raised)."""
        self._protocol = protocol
        self.inbox.on_put = self._arrived
        with self.executor.owned():
            self._arm(self.tick)
            self._resume(None)
        try:
            while self._state is not _State.DONE:
                if not self.executor.spin_until(lambda: self._state is _State.DONE, woken_by_work=False):
                    with self.executor.owned():  # the executor was stopped: so is the protocol
                        if self._state is not _State.DONE:
                            self._resume(STOP_REQUESTED)
        finally:
            self.inbox.on_put = None
        if self._error is not None:
            raise self._error
        return self._result  # type: ignore[return-value]

    def _arrived(self) -> None:
        """An event was put in the inbox (on the executor): go on from it here, or hand it on."""
        if self._state is not _State.WAITING:
            return
        head = self.inbox.head()
        if head is not None and self._here(head):
            self._resume(self.inbox.take())
        else:
            self._hand_on()

    def _here(self, event: InboxEvent) -> bool:
        """May the protocol go on from ``event`` on the thread it landed on?"""
        wait = self._wait
        return self.hot and wait is not None and wait.hot is not None and wait.hot(event)

    def _hand_on(self) -> None:
        self._state = _State.HANDED
        self.executor.post_to_spinner(self._resume_handed)

    def _resume_handed(self) -> None:
        if self._state is _State.HANDED:
            self._resume(self.inbox.take())

    def _arm(self, delay: float) -> None:
        if self._timer is not None:
            self._timer.cancel()
        self._due = time.monotonic() + delay
        self._timer = self.executor.after(delay, self._check_deadline)

    def _check_deadline(self) -> None:
        """On the robot thread, when the deadline it last saw is due. A step's wait ends long before
        its timeout and the next wait moves the deadline on, so the timer follows the deadline and
        wakes the robot thread about once a timeout, not at a fixed tick."""
        if self._state is _State.DONE:
            return
        now = time.monotonic()
        if self._state is _State.WAITING and now >= self._deadline:
            self._resume(None)
            if self._state is _State.DONE:
                return
        self._arm(max(self._deadline - now, 0.0) if self._state is _State.WAITING else self.tick)

    def _resume(self, value: InboxEvent | None) -> None:
        assert self._protocol is not None
        while True:
            self._state = _State.RUNNING
            self.inbox.sleeping = False
            try:
                wait = self._protocol.send(value)  # a fresh protocol takes None as its start
            except StopIteration as end:
                self._finish(end.value, None)
                return
            except BaseException as exc:  # the robot thread raises it from `run`
                self._finish(None, exc)
                return
            self._wait, self._deadline = wait, time.monotonic() + wait.timeout
            if self._deadline < self._due:  # a shorter wait than the one the timer follows
                self._arm(wait.timeout)
            self._state = _State.WAITING
            self.inbox.sleeping = True
            if self.inbox.empty():
                return
            head = self.inbox.head()  # it slept with an event there already: on at once, or hand it on
            if head is None or not self._here(head):
                self._hand_on()
                return
            value = self.inbox.take()

    def _finish(self, result: R | None, error: BaseException | None) -> None:
        self._result, self._error = result, error
        self._state = _State.DONE
        self.inbox.sleeping = False
        if self._timer is not None:
            self._timer.cancel()
        self.executor.wake()
