"""``sqkf robot --id N``: one robot agent as its own process. It connects to the env's
session, serves robotServerInterface, announces itself, registers, waits for the
team, plays its rounds and (optionally) saves its tables."""

from __future__ import annotations

import gc
import sys
from pathlib import Path
from typing import Any

from world.config import WorldConfig
from protocol.interfaces import ROBOT_INTERFACE
from protocol.keys import ENV, Keys
from transport.rpc import RemoteError, serve_interface
from transport.faults import FaultyTransport, LinkOptions
from transport.signals import received, stop_on_signals
from transport.zenoh_session import ZenohTransport
from robot_agent.agent import AgentStats, RobotAgent, RobotServer, StepMessages
from robot_agent.bodies import BodyError, make_body
from robot_agent.broadcast import RobotBroadcast
from robot_agent.camera_fixes import follow_camera
from robot_agent.inbox import Stopped
from robot_agent.progress import RobotProgress
from learning.learners import LearnerConfig, make_learner, team_seeds
from learning.learners.config import checked_config
from learning.learners.keep_policy import KeepUnlessPoorReward
from learning.learners.persistence import load_robot_arrays, read_metadata, save_team
from robot_agent.membership import LinkLost, TeamMismatch

__all__ = ["run_robot", "robot_learner"]


def robot_learner(config: LearnerConfig, robot_id: int, seed: int, tables: Path | None,
                  overrides: dict[str, Any] | None = None):
    """This robot's learner: seeded as in the trainer, or loaded from `sqkf train` tables (§6.4),
    whose parameters ``overrides`` (what the command line set explicitly) then change. It runs
    the plain arithmetic: a robot process loads no compiler (docs/architecture.md §6)."""
    if tables is not None:
        meta = read_metadata(tables)
        config = checked_config(None, str(meta.get("variant", meta["config"].get("kind"))),
                                {**meta["config"], **(overrides or {})})
    if config.kind == "vdn":
        raise ValueError("learner: VDN trains centrally (its error needs every robot's table); train it with "
                         "`sqkf train --learner vdn` and run its tables here with --learner independent --tables")
    learner = make_learner(config, robot_id, team_seeds(config, seed)[robot_id], kernels="plain")
    if tables is not None:
        learner.load_arrays(load_robot_arrays(tables, config, robot_id))
    return learner


def run_robot(robot_id: int, config: LearnerConfig, seed: int, keys: Keys, connect: list[str], rounds: int,
              tables: Path | None = None, save: Path | None = None, wait_timeout: float = 2.0,
              team_timeout: float = 60.0, zenoh_config: str | None = None, trace: bool = True,
              tick: float = 0.25, keep_threshold: float | None = None, world_config: WorldConfig | None = None,
              overrides: dict[str, Any] | None = None, body: str = "sim", body_options: dict[str, Any] | None = None,
              link: LinkOptions = LinkOptions(), checkpoint_every: int = 0,
              step_messages: StepMessages = "publish", mode: str = "client", listen: list[str] | None = None,
              camera_fix: bool = True, link_grace: float = 60.0) -> int:
    """Play ``rounds`` rounds; publishes this robot's state and the trace of its server every ``tick`` s.
    With ``save`` and ``checkpoint_every`` N > 0 the tables are also written after every N-th round.
    ``overrides`` change the parameters of loaded ``tables``; the leader plans in ``world_config``.
    ``mode`` ``peer`` (with ``listen``): the robots also link to each other directly, learning of
    one another through the env (Zenoh gossip), so an action list skips the env's hop.
    ``camera_fix``: a hardware body corrects its odometry with the vision agent's estimates of
    this robot's marker, when a camera runs (`robot_agent.camera_fixes`). ``link_grace``: how
    long the robot waits for an env that stopped answering (its link dropped, or the env is
    being restarted); after it, the robot writes its tables and exits with code 3."""
    if checkpoint_every < 0:
        raise ValueError(f"checkpoint_every: must be >= 0 rounds, got {checkpoint_every}")
    asked_to_stop = stop_on_signals()  # SIGINT or SIGTERM at any moment ends the robot cleanly (130 / 143)
    learner = robot_learner(config, robot_id, seed, tables, overrides)
    arbitrator = planner = None
    if learner.config.arbitrate:  # §2.5: every robot watches for a local minimum; robot 0 leads and plans
        from learning.planning.arbitrator import arbitrator_for
        from learning.planning.box_planner import planner_for

        cfg = learner.config
        arbitrator = arbitrator_for(cfg)
        planner = planner_for(world_config or WorldConfig(n_robots=cfg.n_robots), cfg) if robot_id == 0 else None
    if keep_threshold is not None:  # §6.4: keep the last push unless its reward was poor
        learner = KeepUnlessPoorReward(learner, keep_threshold)  # type: ignore[assignment]
    try:  # the sim body, or a hardware backend that drives this robot's pushes (§6.2)
        robot_body = make_body(body, body_options)
    except BodyError as exc:
        print(f"robot {robot_id}: {exc}", file=sys.stderr, flush=True)
        return 1
    if mode == "client":
        print(f"robot {robot_id}: waiting up to {team_timeout:g} s for the env at {', '.join(connect) or zenoh_config}",
              file=sys.stderr, flush=True)
    try:
        transport = link.wrap(ZenohTransport.open(mode, listen=listen or (), connect=connect, config_file=zenoh_config,
                                                  wait=team_timeout, stop=asked_to_stop))
    except InterruptedError:  # a stop while the env was still awaited: the command says which signal
        robot_body.close()
        return 0
    agent = RobotAgent(robot_id, learner, transport, keys, learner.config.n_robots, wait_timeout=wait_timeout,
                       rpc_timeout=link.rpc_timeout, rpc_retries=link.rpc_retries, arbitrator=arbitrator,
                       planner=planner, body=robot_body, step_messages=step_messages, link_grace=link_grace)
    robot_body.on_lost(agent.stop)  # e.g. a lost serial link stops the robot's part in the round
    stop_on_signals(agent.stop)
    if asked_to_stop.is_set():  # it came while the learner loaded or the session opened
        agent.stop()
    broadcast: RobotBroadcast | None = None

    def save_tables(done: AgentStats) -> None:  # atomic: temp file, fsync, rename
        if save is not None:
            save_team(save, learner.config, {robot_id: learner.arrays()},
                      {"seed": seed, "robot": robot_id, "rounds_trained": done.rounds,
                       "unheard_steps": [list(u) for u in agent.unheard]})

    def kept() -> str:
        """After a failure: what was learned is written all the same."""
        if save is None or agent.stats.steps == 0:
            return ""
        save_tables(agent.stats)
        return f" (its tables, {agent.stats.rounds} rounds, are in {save})"

    def on_env(key: str, alive: bool) -> None:
        # the env's token went away (it crashed, shut down, or the link dropped) or came back: the
        # agent waits for it up to link_grace s, then registers again and plays on
        agent.membership.env_presence(alive)

    try:
        watch = transport.watch(keys.alive(ENV), on_env, agent.executor)
        broadcast = RobotBroadcast(transport, keys, agent, tick=tick, trace=trace)
        fixes = follow_camera(transport, keys, robot_id, robot_body) if camera_fix else None  # the body's own thread
        serve_interface(transport, ROBOT_INTERFACE, RobotServer(agent), lambda m: keys.robot_rpc(robot_id, m),
                        trace=broadcast.tracer, executor=agent.executor)
        transport.declare_token(keys.alive("robot", robot_id))
        with agent.executor.owned():  # the robot thread's, as its rounds are (`RobotAgent.run`)
            agent.membership.await_first_env(watch, team_timeout)
            agent.register()  # after the team-size check (TeamMismatch)
            agent.membership.wait_for_team(team_timeout)

        progress = RobotProgress(agent, rounds)

        def after_round(done: AgentStats) -> None:
            progress.round_done(done)
            if checkpoint_every > 0 and done.rounds % checkpoint_every == 0:
                save_tables(done)

        gc.freeze()  # the start-up objects (pydantic, zenoh) leave the collector: no 30 ms full passes mid-step
        try:
            stats = agent.run(rounds, env_timeout=team_timeout, after_round=after_round)
        except LinkLost as exc:  # nothing learned is lost: the tables are written before the robot goes
            save_tables(agent.stats)
            where = f"; its tables are in {save}" if save is not None else "; no --save, so its tables are not kept"
            print(f"robot {robot_id}: {exc} after {agent.stats.rounds} rounds{where}", file=sys.stderr, flush=True)
            return 3
        finally:
            progress.close()
        agent.stop()
        broadcast.close()
        watch.close()
        if fixes is not None:
            fixes.close()
        save_tables(stats)
        planned = f", {agent.planned_steps} planned by the leader" if arbitrator is not None else ""
        if body_said := robot_body.summary():
            planned += f", {body_said}"
        rejoined = f", {stats.rejoins} rejoins" if stats.rejoins else ""
        if away := agent.membership.away:
            rejoined += f", the env lost {len(away)} times for {sum(away):.1f} s in all"
        if isinstance(transport, FaultyTransport):
            state = agent.state()
            planned += (f"; faults injected: {transport.counts.summary()}; {state.retries} retries, "
                        f"{state.timeouts} calls unanswered, {agent.sequence.recovered_lists} lists rebuilt")
        print(f"robot {robot_id}: {stats.rounds} rounds, {stats.steps} steps, {stats.lost_wakeups} lost wake-ups"
              f"{rejoined}{planned}", flush=True)
        return 0
    except Stopped:
        if received() is None:  # else the command says which signal stopped it
            print(f"robot {robot_id}: stopped before the team played", flush=True)
        return 0
    except TeamMismatch as exc:
        print(f"robot {robot_id}: {exc}{kept()}", file=sys.stderr, flush=True)
        return 2
    except (RemoteError, TimeoutError) as exc:
        if agent.stopping:  # a call or wait that the stop cut short
            if received() is None:
                print(f"robot {robot_id}: stopped", flush=True)
            return 0
        print(f"robot {robot_id}: {exc}{kept()}", file=sys.stderr, flush=True)
        return 1
    finally:
        if broadcast is not None:
            broadcast.close()
        robot_body.close()  # a Pioneer: STOP, motors off, CLOSE
        transport.close()
