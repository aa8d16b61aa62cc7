"""The one-way step-critical path (issue #17): a robot's `StepReport` publication stands for
``setRobotAction`` + ``setRobotReady`` (thesis Appendix, envServerInterface) with the step
event as its acknowledgement; a report the env refuses changes nothing, and a robot whose
report was lost says it again as the two calls, learning exactly what it would have."""

from __future__ import annotations

import threading
import time

import pytest

from world.config import WorldConfig
from env_service.reports import StepReports
from env_service.service import EnvService, Publish
from world.kinematic import World
from protocol.codec import Packed, encode
from protocol.keys import Keys
from protocol.models import RobotData, SetRobotAction, StepEvent, StepReport
from transport.inprocess import InProcessTransport

from test_distributed_inprocess import assert_same_as_in_process, run_distributed

KEYS = Keys("t")


@pytest.fixture
def env():
    notices: list = []
    service = EnvService(World(WorldConfig(max_steps=4)), seed=3, notify=notices.append)
    transport = InProcessTransport()
    reports = StepReports(transport, KEYS, service)
    for i in range(3):
        service.add_robot(RobotData(robot_id=i, url=f"sqkf/t/robot/{i}"))
    return service, transport, reports, notices


def report(transport: InProcessTransport, robot_id: int, action: int, *, on: int | None = None, step: int = 0) -> None:
    key = KEYS.step_report(robot_id if on is None else on)
    transport.publish(key, encode(StepReport(robot_id=robot_id, action=action, round=0, step=step)))


def steps(notices: list) -> list[StepEvent]:
    return [n.event.message() for n in notices if isinstance(n, Publish) and isinstance(n.event, Packed)]


def test_the_last_report_applies_the_step_with_every_robots_action(env):
    """§6.3: each robot sets its action and readiness; the last one's completes the barrier
    and the box response runs, with the actions the reports carried."""
    _, transport, _, notices = env
    report(transport, 0, 4)
    report(transport, 1, 2)
    assert steps(notices) == []
    report(transport, 2, 0)
    assert [e.actions for e in steps(notices)] == [(4, 2, 0)]


def test_a_report_on_another_robots_key_is_refused_and_changes_nothing(env):
    """A robot reports only for itself: robot 1's report on robot 2's key sets nothing."""
    service, transport, reports, _ = env
    report(transport, 1, 3, on=2)
    assert reports.refused == 1
    assert service.actions == {} and service.ready == set()


def test_a_report_the_barrier_refuses_changes_nothing(env):
    """A report for a step that has not begun is the wrong phase: refused, nothing recorded."""
    service, transport, reports, _ = env
    report(transport, 0, 1, step=5)
    assert reports.refused == 1
    assert service.actions == {} and service.ready == set()


def test_a_repeated_report_is_a_retry_and_changes_nothing(env):
    """The same report twice (a duplicated publication) leaves one action and one readiness."""
    service, transport, reports, _ = env
    report(transport, 0, 1)
    report(transport, 0, 1)
    assert reports.refused == 0
    assert service.actions == {0: 1} and service.ready == {0}


def test_a_report_after_the_call_with_the_same_action_is_a_retry(env):
    """A robot that recovered by calling set_robot_action may see its late report arrive: same
    action, so nothing changes and nothing is refused."""
    service, transport, reports, _ = env
    service.set_robot_action(SetRobotAction(robot_id=0, action=2, round=0, step=0))
    report(transport, 0, 2)
    assert reports.refused == 0 and service.actions == {0: 2} and service.ready == {0}


class LosesReports(InProcessTransport):
    """Every ``every``-th step report published is lost on the way."""

    def __init__(self, every: int) -> None:
        super().__init__()
        self.every, self.sent, self.dropped = every, 0, 0

    def publish(self, key: str, payload: bytes) -> None:
        if "/env/report/" in key:
            self.sent += 1
            if self.sent % self.every == 0:
                self.dropped += 1
                return
        super().publish(key, payload)


def test_a_lost_report_is_said_again_as_calls_and_the_rounds_are_unchanged():
    """docs/architecture.md §5: a robot never waits forever. With no step event after its report, it sends
    set_robot_action + set_robot_ready; the rounds equal the in-process trainer's."""
    transport = LosesReports(every=5)
    events, _ = run_distributed("sqkf", rounds=1, seed=29, transport=transport, wait_timeout=0.1)
    assert transport.dropped > 0
    assert_same_as_in_process(events, "sqkf", rounds=1, seed=29)


@pytest.mark.parametrize("kind", ["sqkf", "independent"])
def test_the_rpc_step_messages_play_the_same_rounds(kind):
    """The thesis's calls (``--step-messages rpc``) and the one-way messages are two wires for
    one protocol: both give exactly the in-process trainer's rounds."""
    events, _ = run_distributed(kind, rounds=1, seed=31, step_messages="rpc")
    assert_same_as_in_process(events, kind, rounds=1, seed=31)


class Witnessed:
    """A learner that notes the threads it is called on, and any call made while another was in it."""

    def __init__(self, learner) -> None:  # type: ignore[no-untyped-def]
        self.inner, self.threads, self.overlaps, self._inside = learner, set(), 0, 0

    def __getattr__(self, name: str):  # type: ignore[no-untyped-def]
        value = getattr(self.inner, name)
        if name in ("select", "learn", "start_round"):
            def called(*args, **kwargs):  # type: ignore[no-untyped-def]
                self.threads.add(threading.get_ident())
                self._inside += 1
                if self._inside > 1:
                    self.overlaps += 1
                try:
                    time.sleep(0)  # yields the GIL: another thread in the learner now would be caught
                    return value(*args, **kwargs)
                finally:
                    self._inside -= 1
            return called
        return value


def test_a_robots_step_runs_where_its_message_lands_one_piece_at_a_time():
    """docs/architecture.md §6: one owner per robot. Its step goes on where its step event or list
    lands (in one process, the sender's thread), so its learner is entered from more than the
    robot thread; yet never by two threads at once; and the rounds are the in-process trainer's."""
    witnessed: list[Witnessed] = []

    def wrap(learners):  # type: ignore[no-untyped-def]
        witnessed.extend(Witnessed(lr) for lr in learners)
        return witnessed

    events, agents = run_distributed("sqkf", rounds=2, seed=37, wrap_learners=wrap)
    assert [w.overlaps for w in witnessed] == [0, 0, 0]
    assert max(len(w.threads) for w in witnessed) > 1
    assert_same_as_in_process(events, "sqkf", rounds=2, seed=37)
