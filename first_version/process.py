"""``sqkf first-version world|learner|assistant``: the first-version agents (thesis §3.3)
as processes. Each announces itself with a liveliness token; the world agent starts the
run once the learner and every assistant are there, and prints how it ended."""

from __future__ import annotations

import numpy as np

from protocol.keys import Keys
from first_version.agents import AssistantAgent, LearnerAgent, WorldAgent
from first_version.system import FirstVersionWorld, LearningEvolutionAgent

__all__ = ["run_role"]


def run_role(role: str, keys: Keys, connect: list[str], *, robot_id: int = 0, n_robots: int = 3, seed: int = 0,
             max_steps: int = 400, goal_switch: tuple[int, tuple[float, float]] | None = None,
             startup_timeout: float = 60.0, search: bool = False, hold: float | None = None,
             generations: int = 15, observed: bool = False) -> int:
    from transport.signals import stop_on_signals
    from transport.zenoh_session import ZenohTransport

    stop = stop_on_signals()
    transport = ZenohTransport.open("client", connect=connect)
    try:
        if role == "world":
            agent = WorldAgent(transport, keys, FirstVersionWorld(), n_robots, goal_switch, hold=hold,
                               observed=observed)
            want = {keys.alive("fv-learner"), *(keys.alive("fv-assistant", i) for i in range(n_robots))}
            if observed:
                want.add(keys.alive("vision"))
            watch = transport.watch(keys.alive_all)
            print("READY first-version world", flush=True)
            if not watch.wait_for(lambda alive: want <= alive, startup_timeout):
                print("first-version world: the learner and assistants did not all come", flush=True)
                return 1
            watch.close()
            if search:  # §3.3.3: first find the box; the finder leads (its learning/evolution agent decides)
                from first_version.system import search_box

                leader, ticks, _ = search_box(agent.world, n_robots, np.random.default_rng(seed))
                print(f"first-version world: robot {leader} found the box after {ticks} ticks and leads", flush=True)
            reached = agent.run(max_steps, stop)
            w = agent.world
            print(f"first-version world: {'reached' if reached else 'not reached'} after {agent.step} steps, box at "
                  f"({w.box[0]:.1f}, {w.box[1]:.1f}), goal ({w.goal[0]:.0f}, {w.goal[1]:.0f}), {w.swept} swept, "
                  f"{agent.reused} steps on the last command, {agent.seen} box poses from the camera",
                  flush=True)
            agent.close()
            return 0 if reached else 1
        if role == "learner":
            learner = LearnerAgent(transport, keys, LearningEvolutionAgent(n_robots, rng=np.random.default_rng(seed),
                                                                           generations=generations))
            transport.declare_token(keys.alive("fv-learner"))
            print("READY first-version learner", flush=True)
            n = learner.run(stop)
            learner.close()
            print(f"first-version learner: {n} decisions, {dict(learner.agent.arbitrator.picks)}", flush=True)
            return 0
        if role == "assistant":
            assistant = AssistantAgent(transport, keys, robot_id)
            transport.declare_token(keys.alive("fv-assistant", robot_id))
            print(f"READY first-version assistant {robot_id}", flush=True)
            n = assistant.run(stop)
            assistant.close()
            print(f"first-version assistant {robot_id}: {n} commands", flush=True)
            return 0
        raise ValueError(f"role: {role!r} is not world, learner or assistant")
    finally:
        transport.close()
