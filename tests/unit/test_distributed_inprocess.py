"""The step protocol of docs/architecture.md §5 with the env and every robot as separate agents
(threads) over the in-process transport: same seed, same actions, box trajectory and
rewards as the in-process trainer path (issue #3 item 7, in one process)."""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np
import pytest

from world.config import WorldConfig
from env_service.runtime import EnvRuntime
from world.kinematic import World
from protocol.codec import decode
from protocol.keys import Keys
from protocol.models import StepEvent
from transport.inprocess import InProcessTransport
from robot_agent.agent import RobotAgent
from learning.learners import LearnerConfig, make_team
from learning.training.from_log import replay_robot
from learning.training.stepwise import run_round_stepwise
from env_service.event_log import read_rows

from inprocess import play

CFG = WorldConfig(max_steps=60, dynamic_rate=0.05, removable_fraction=1.0)  # obstacles come and go (§4.3)


class LosesStepEvents(InProcessTransport):
    """Fault injection at the transport's edge: the first subscriber to the env's events
    (robot 0's wake-ups) misses the step event of every ``every``-th step."""

    def __init__(self, every: int) -> None:
        super().__init__()
        self.every = every
        self.dropped = 0
        self._victim: object = None

    def subscribe(self, key_expr, listener, executor=None):
        if self._victim is None and key_expr.endswith("/env/events"):
            self._victim = listener

            def lossy(key: str, payload: bytes) -> None:
                if b"StepEvent" in payload and decode(payload, StepEvent).step % self.every == 0:
                    self.dropped += 1
                    return
                listener(key, payload)

            return super().subscribe(key_expr, lossy, executor)
        return super().subscribe(key_expr, listener, executor)


def run_distributed(kind: str, rounds: int, seed: int, transport: InProcessTransport | None = None,
                    wait_timeout: float = 0.5, step_messages: str = "publish",
                    wrap_learners: Callable[[list], list] = lambda team: team, event_log: Path | None = None
                    ) -> tuple[list[StepEvent], list[RobotAgent]]:
    transport = transport or InProcessTransport()
    keys = Keys("inproc")
    env = EnvRuntime(transport, keys, World(CFG), seed=seed, event_log=event_log)
    learners = wrap_learners(make_team(LearnerConfig(kind=kind), seed=seed))
    agents = [RobotAgent(i, lr, transport, keys, CFG.n_robots, wait_timeout=wait_timeout,
                         step_messages=step_messages) for i, lr in enumerate(learners)]
    events: list[StepEvent] = []
    transport.subscribe(keys.env_events, lambda k, p: events.append(decode(p, StepEvent))
                        if b"StepEvent" in p else None)
    play(transport, keys, env, agents, rounds)
    return events, agents


def assert_same_as_in_process(events: list[StepEvent], kind: str, rounds: int, seed: int) -> None:
    world = World(CFG)
    world.seed_rounds(seed)  # the env's first round is round 0 of the same seed
    learners = make_team(LearnerConfig(kind=kind), seed=seed)
    expected_actions, expected_rewards, expected_poses = [], [], []
    for _ in range(rounds):
        a, r, p = run_round_stepwise(world, learners)
        expected_actions.append(a)
        expected_rewards.append(r)
        expected_poses.append(p[1:])
    got_actions = np.array([e.actions for e in events])
    np.testing.assert_array_equal(got_actions, np.concatenate(expected_actions))
    np.testing.assert_array_equal([e.reward for e in events], np.concatenate(expected_rewards))
    np.testing.assert_array_equal([[e.box.x, e.box.y, e.box.theta] for e in events], np.concatenate(expected_poses))


@pytest.mark.parametrize("kind", ["sqkf", "independent", "team", "hysteretic", "lenient", "distributed", "iqkf"])
def test_distributed_rounds_equal_in_process_rounds(kind):
    events, _ = run_distributed(kind, rounds=2, seed=17)
    assert_same_as_in_process(events, kind, rounds=2, seed=17)


def test_a_robot_that_misses_wakeups_recovers_them_from_the_round_state():
    """docs/architecture.md §5: a robot waits with a timeout, never forever, and recovers a lost wake-up
    by asking the env where the round stands; it then learns exactly what it would have."""
    transport = LosesStepEvents(every=7)
    events, agents = run_distributed("sqkf", rounds=1, seed=23, transport=transport, wait_timeout=0.1)
    assert transport.dropped > 0
    assert agents[0].stats.lost_wakeups >= transport.dropped
    assert_same_as_in_process(events, "sqkf", rounds=1, seed=23)


def test_an_absent_slot_takes_the_lowest_action_nobody_took():
    """§4.2.1: SQKF prefixes are distinct actions; a missing teammate's slot is filled so they stay so."""
    from robot_agent.agent import fill_absent

    assert fill_absent((3, -1, 0)) == (3, 1, 0)
    assert fill_absent((-1, -1)) == (0, 1)
    assert fill_absent((2, 5)) == (2, 5)


def _assert_tables_equal_the_replay(log: Path, agents: list[RobotAgent], kind: str, seed: int) -> None:
    """Each robot's tables equal a fresh learner's taught the env log's steps it pushed in; the
    exploration stream (``rng_state``) differs by the choices made, which a replay does not make."""
    fresh = make_team(LearnerConfig(kind=kind), seed=seed)
    for agent, learner in zip(agents, fresh):
        replayed = replay_robot(read_rows(log), learner, agent.robot_id)
        assert (replayed.steps, replayed.rounds) == (agent.stats.steps, agent.stats.rounds)
        got, want = agent.learner.arrays(), learner.arrays()
        for name in set(got) - {"rng_state"}:
            np.testing.assert_array_equal(got[name], want[name], err_msg=f"robot {agent.robot_id}: {name}")


@pytest.mark.parametrize("kind", ["sqkf", "independent"])
def test_a_robots_tables_equal_the_env_logs_steps_replayed_through_its_learner(kind, tmp_path):
    """Issue #31 (nothing learned is lost, nothing twice): the env's event log holds every step
    a robot learned from (eq 4.2's update of the pushed entry), with obstacles that come and go."""
    log = tmp_path / "events.jsonl"
    _, agents = run_distributed(kind, rounds=2, seed=17, event_log=log)
    _assert_tables_equal_the_replay(log, agents, kind, seed=17)


def test_steps_recovered_after_lost_wakeups_are_the_ones_the_env_logged(tmp_path):
    """A robot that missed step events asks for them again (get_step_event): what it learns is
    what the log holds."""
    log = tmp_path / "events.jsonl"
    transport = LosesStepEvents(every=5)
    _, agents = run_distributed("sqkf", rounds=1, seed=23, transport=transport, wait_timeout=0.1, event_log=log)
    assert transport.dropped > 0
    _assert_tables_equal_the_replay(log, agents, "sqkf", seed=23)
