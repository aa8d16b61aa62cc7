"""Play rounds of the step protocol (docs/architecture.md §5) with the env and every robot as agents
of this process over one transport, usually the in-process one, each on its own thread and
executor: the harness of the tests that compare with the trainer and of the benchmark that
measures our own work with no network."""

from __future__ import annotations

import threading
from typing import Callable, Sequence

from env_service.runtime import EnvRuntime
from protocol.interfaces import ROBOT_INTERFACE
from protocol.keys import Keys
from transport.rpc import serve_interface
from transport.trace import Tracer
from transport.base import Transport
from robot_agent.agent import RobotAgent, RobotServer

__all__ = ["play"]


def play(transport: Transport, keys: Keys, env: EnvRuntime, agents: Sequence[RobotAgent], rounds: int,
         tracers: Sequence[Tracer | None] | None = None, before_close: Callable[[], None] = lambda: None,
         timeout: float = 120.0) -> None:
    """Serve each robot, register, run ``rounds`` rounds in threads, then close everything;
    `RuntimeError` if a robot has not finished within ``timeout`` seconds."""
    tracers = tracers or [None] * len(agents)
    for agent, tracer in zip(agents, tracers):
        serve_interface(transport, ROBOT_INTERFACE, RobotServer(agent),
                        lambda m, i=agent.robot_id: keys.robot_rpc(i, m), trace=tracer, executor=agent.executor)
        agent.register()
    threads = [threading.Thread(target=a.run, args=(rounds,)) for a in agents]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout)
    for agent in agents:
        agent.stop()
    before_close()
    env.close()
    for agent in agents:
        agent.close()
    if any(t.is_alive() for t in threads):
        raise RuntimeError("robots did not finish")
