"""A slow world steps on a thread of its own (issue #16 item 2, docs/architecture.md §6): while its
box response runs, the env still answers, over real Zenoh sessions, every read-only call from
the scene before it, and no other thread touches the World (thesis §6.3: the env server's
synchronisation thread applies the step once every robot is ready)."""

from __future__ import annotations

import threading
from typing import Any, Sequence

import pytest

from world.config import WorldConfig
from env_service.runtime import EnvRuntime
from world.kinematic import StepResult, World
from protocol.keys import Keys
from protocol.models import RobotData, RobotId, RoundPhase, SetRobotAction
from transport.rpc import EnvClient
from transport.zenoh_session import ZenohTransport
from waiting import wait_until

CFG = WorldConfig(max_steps=50)


class SlowWorld(World):
    """A World whose box response waits until the test lets it finish, and which notes every
    thread that touches it once watching starts."""

    step_is_quick = False  # as the pymunk world: stepped on the env's world thread

    def __init__(self, config: WorldConfig) -> None:
        self.watching = False
        self.threads: set[int] = set()
        self.stepping, self.release = threading.Event(), threading.Event()
        super().__init__(config)

    def __getattribute__(self, name: str) -> Any:
        if name not in ("watching", "threads", "stepping", "release") and object.__getattribute__(self, "watching"):
            object.__getattribute__(self, "threads").add(threading.get_ident())
        return object.__getattribute__(self, name)

    def step(self, actions: Sequence[int]) -> StepResult:
        self.stepping.set()
        assert self.release.wait(30), "the test never released the step"
        return super().step(actions)


@pytest.fixture
def slow_env():
    env_bus = ZenohTransport.open("router", listen=["tcp/127.0.0.1:0"], admin=True)
    endpoint = next(loc for loc in env_bus.router_locators() if loc.startswith("tcp/"))
    caller = ZenohTransport.open("client", connect=[endpoint])
    keys, world = Keys("loop"), SlowWorld(CFG)
    runtime = EnvRuntime(env_bus, keys, world, seed=2, trace=False)
    client = EnvClient(caller, keys.env_rpc, timeout=5.0)
    try:
        yield runtime, world, client
    finally:
        world.release.set()
        runtime.close()
        caller.close()
        env_bus.close()


def test_reads_are_answered_while_a_slow_step_runs_and_only_the_loop_touches_the_world(slow_env):
    """§6.3 step barrier: the last robot's readiness starts the box response (eq 3.12-3.14);
    while it runs, reads answer with the state before the step and the ready robot has its
    reply; afterwards the step is applied, and the World saw one thread only."""
    runtime, world, client = slow_env
    for i in range(CFG.n_robots):
        client.add_robot(RobotData(robot_id=i, url=f"r{i}"))
    world.watching = True
    for i in range(CFG.n_robots):
        client.set_robot_action(SetRobotAction(robot_id=i, action=i, round=0, step=0))
    for i in range(CFG.n_robots - 1):
        client.set_robot_ready(RobotId(robot_id=i, round=0, step=0))
    last_reply = threading.Event()
    last = threading.Thread(target=lambda: (client.set_robot_ready(RobotId(robot_id=2, round=0, step=0)),
                                            last_reply.set()))
    last.start()
    assert world.stepping.wait(10), "the last readiness did not start the step"

    assert last_reply.wait(5), "the last robot's readiness was not answered ahead of the step"
    state = client.get_round_state(timeout=1.0)
    assert (state.step, state.phase, state.ready) == (0, RoundPhase.CHOOSING, (0, 1, 2))
    assert client.all_robot_ready(timeout=1.0).value
    assert len(client.get_obstacle_group(timeout=1.0).obstacles) > 0
    client.get_box_pose(timeout=1.0)
    assert not world.release.is_set()

    world.release.set()
    last.join(10)
    assert wait_until(lambda: client.get_round_state().step == 1, 10), "the step was never applied"
    assert world.threads == {runtime.world_thread.thread.ident}, "a thread other than the world thread touched it"
