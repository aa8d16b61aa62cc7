"""A real run of the step protocol (env, three SQKF robot agents with their broadcasts,
docs/architecture.md §5) over the in-process transport, recorded to MCAP: the material the observer
tests read."""

from __future__ import annotations

import threading
from pathlib import Path

from world.config import WorldConfig
from env_service.runtime import EnvRuntime
from world.kinematic import World
from protocol.keys import Keys
from observer.world_recorder import WorldRecorder
from transport.inprocess import InProcessTransport
from robot_agent.agent import RobotAgent
from robot_agent.broadcast import RobotBroadcast
from learning.learners import LearnerConfig, make_team

from inprocess import play

WORLD = "obs"
CFG = WorldConfig(max_steps=80)


def record_inprocess_run(path: Path) -> list[tuple[str, bytes]]:
    """Record 2 rounds to ``path``; returns every (key, payload) published, collected
    independently of the recorder."""
    transport, keys = InProcessTransport(), Keys(WORLD)
    seen: list[tuple[str, bytes]] = []
    lock = threading.Lock()
    recorder = WorldRecorder(path, WORLD)

    def tap(key: str, payload: bytes) -> None:
        with lock:  # one order for both
            seen.append((key, payload))
            recorder.write(key, payload)

    transport.subscribe(keys.everything, tap)
    env = EnvRuntime(transport, keys, World(CFG), seed=4, tick=0.02)
    agents = [RobotAgent(i, lr, transport, keys, CFG.n_robots, wait_timeout=0.5)
              for i, lr in enumerate(make_team(LearnerConfig(kind="sqkf"), seed=4))]
    casts = [RobotBroadcast(transport, keys, a, tick=0.02) for a in agents]
    play(transport, keys, env, agents, 2, tracers=[c.tracer for c in casts],
         before_close=lambda: [c.close() for c in casts])
    recorder.close()
    return seen


