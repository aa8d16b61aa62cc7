"""The robot's step protocol run where its message lands (docs/architecture.md §6): the driver
goes on from an event on the thread that put it in the inbox when the protocol's wait says it
may (the step's own event or list, thesis §4.2.1's hand-over), and hands every other event,
and every timeout of ``becomeWaiting``, to the robot thread."""

from __future__ import annotations

import threading
import time

import pytest

from protocol.models import ActionList
from robot_agent.driver import ProtocolDriver, Steps, Wait
from robot_agent.inbox import WAKE_UP, Inbox, InboxEvent, ListArrived, WakeUp
from transport.executor import Executor

A_LIST = ListArrived(ActionList(actions=(1,), is_initial_action=True, step=0))


def _lists_are_hot(event: InboxEvent) -> bool:
    return isinstance(event, ListArrived)


class _Recorder:
    """A protocol that waits ``waits`` times and notes, for each event it got, the thread it went on on."""

    def __init__(self, waits: int, timeout: float = 30.0) -> None:
        self.waits, self.timeout = waits, timeout
        self.went_on: list[tuple[InboxEvent | None, int]] = []

    def steps(self) -> Steps[int]:
        for _ in range(self.waits):
            event = yield Wait(self.timeout, _lists_are_hot)
            self.went_on.append((event, threading.get_ident()))
        return len(self.went_on)


def _drive(protocol: Steps[int], executor: Executor, inbox: Inbox) -> tuple[threading.Thread, list[object]]:
    """The robot thread: runs the driver; its outcome (a result or an exception) lands in the list."""
    outcome: list[object] = []

    def robot_thread() -> None:
        try:
            outcome.append(ProtocolDriver(executor, inbox).run(protocol))
        except BaseException as exc:  # noqa: BLE001 — the test reads it
            outcome.append(exc)

    t = threading.Thread(target=robot_thread)
    t.start()
    return t, outcome


def _put_from_a_callback_thread(executor: Executor, inbox: Inbox, event: InboxEvent) -> int:
    """As Zenoh's thread does: the handler is posted to the executor, which runs it there."""
    t = threading.Thread(target=lambda: executor.post(inbox.put, event))
    t.start()
    t.join()
    assert t.ident is not None
    return t.ident


def _until_waiting(inbox: Inbox) -> None:
    deadline = threading.Event()
    for _ in range(200):
        if inbox.sleeping:
            return
        deadline.wait(0.01)
    raise AssertionError("the protocol never slept")


def test_an_event_its_wait_calls_hot_is_gone_on_from_where_it_landed():
    """The step's list (§4.2.1) goes on on Zenoh's thread: no wake-up of the robot thread."""
    executor, inbox, rec = Executor("r", where_it_lands=True), Inbox(), _Recorder(1)
    robot, outcome = _drive(rec.steps(), executor, inbox)
    _until_waiting(inbox)
    landed_on = _put_from_a_callback_thread(executor, inbox, A_LIST)
    robot.join(10)
    assert outcome == [1] and rec.went_on == [(A_LIST, landed_on)]


def test_any_other_event_is_gone_on_from_on_the_robot_thread():
    """awakeMe (thesis Appendix) is followed by a call to the env: that must not run on Zenoh's thread."""
    executor, inbox, rec = Executor("r", where_it_lands=True), Inbox(), _Recorder(1)
    robot, outcome = _drive(rec.steps(), executor, inbox)
    _until_waiting(inbox)
    _put_from_a_callback_thread(executor, inbox, WAKE_UP)
    robot.join(10)
    assert outcome == [1] and rec.went_on == [(WAKE_UP, robot.ident)]


def test_a_wait_that_times_out_goes_on_with_none_on_the_robot_thread():
    """becomeWaiting(timeout) ends with nothing after ``timeout`` s: the lost wake-up's recovery."""
    executor, inbox, rec = Executor("r", where_it_lands=True), Inbox(), _Recorder(1, timeout=0.05)
    robot, outcome = _drive(rec.steps(), executor, inbox)
    robot.join(10)
    assert outcome == [1] and rec.went_on == [(None, robot.ident)]


def test_a_shorter_wait_after_a_long_one_times_out_at_its_own_deadline():
    """The timer follows the deadline of the wait in force (becomeWaiting(timeout)): a 0.05 s
    wait after a 30 s one that an event ended goes on with nothing within seconds, not 30 s."""

    def steps() -> Steps[list]:
        first = yield Wait(30.0, _lists_are_hot)
        second = yield Wait(0.05, _lists_are_hot)
        return [first, second]

    executor, inbox = Executor("r", where_it_lands=True), Inbox()
    driver = ProtocolDriver(executor, inbox, tick=0.01)
    outcome: list[object] = []
    robot = threading.Thread(target=lambda: outcome.append(driver.run(steps())))
    robot.start()
    give_up = time.monotonic() + 10
    while driver._due < time.monotonic() + 20:  # the timer follows the 30 s wait now
        assert time.monotonic() < give_up, "the timer never took up the first wait's deadline"
        threading.Event().wait(0.005)
    _put_from_a_callback_thread(executor, inbox, A_LIST)
    robot.join(10)
    assert not robot.is_alive() and outcome == [[A_LIST, None]]


def test_events_that_came_while_the_protocol_ran_are_taken_in_order():
    """Nothing is lost or reordered: what arrives while the protocol is busy waits in the inbox."""
    executor, inbox, rec = Executor("r", where_it_lands=True), Inbox(), _Recorder(3)
    with executor.owned():  # the robot is busy: both arrive before it sleeps
        inbox.put(WAKE_UP)
        inbox.put(A_LIST)
    robot, outcome = _drive(rec.steps(), executor, inbox)
    _until_waiting(inbox)
    _put_from_a_callback_thread(executor, inbox, A_LIST)
    robot.join(10)
    assert outcome == [3] and [type(e) for e, _ in rec.went_on] == [WakeUp, ListArrived, ListArrived]


def test_what_the_protocol_raises_where_its_event_landed_is_raised_on_the_robot_thread():
    """A failure on Zenoh's thread ends the robot's run with that error, not a log line in Zenoh's."""
    executor, inbox = Executor("r", where_it_lands=True), Inbox()

    def failing() -> Steps[int]:
        yield Wait(30.0, _lists_are_hot)
        raise ValueError("the learner refused the state")

    robot, outcome = _drive(failing(), executor, inbox)
    _until_waiting(inbox)
    _put_from_a_callback_thread(executor, inbox, A_LIST)
    robot.join(10)
    assert len(outcome) == 1 and isinstance(outcome[0], ValueError)


@pytest.mark.parametrize("hot", [True, False])
def test_the_driver_is_asleep_exactly_while_the_protocol_waits(hot):
    """amSleeping (thesis Appendix) is true while the protocol waits, false once it went on."""
    executor, inbox, rec = Executor("r", where_it_lands=True), Inbox(), _Recorder(1)
    robot, outcome = _drive(rec.steps(), executor, inbox)
    _until_waiting(inbox)
    assert inbox.sleeping
    _put_from_a_callback_thread(executor, inbox, A_LIST if hot else WAKE_UP)
    robot.join(10)
    assert outcome == [1] and not inbox.sleeping
