"""``sqkf robot``, ``sqkf pioneer-emulator`` and ``sqkf first-version``: the robot side's
sub-commands (argument parsing; the processes are `robot_agent.process` and
`robot_agent.evolution.process`)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from robot_agent.commands.options import (LEARNERS, connect_from_args, learner_from_args, learner_opts, link_from_args,
                                          link_opts, overrides_from_args, world_from_args, world_opts, zenoh_opts)

__all__ = ["add_robot_commands"]


def _triple(text: str, what: str) -> tuple[float, float, float]:
    try:
        x, y, t = (float(v) for v in text.split(","))
    except ValueError:
        raise ValueError(f"{what} {text!r}: expected x,y,theta") from None
    return x, y, t


def _body_options(args: argparse.Namespace) -> dict[str, Any]:
    """What a hardware body backend is built from (the sim body needs nothing)."""
    if args.backend == "sim":
        return {}
    return {"port": args.port, "model": args.model, "mm_per_unit": args.mm_per_unit,
            "origin": _triple(args.origin, "--origin")}


def cmd_robot(args: argparse.Namespace) -> int:
    from protocol.keys import Keys
    from robot_agent.process import run_robot

    world = world_from_args(args)
    if not 0 <= args.id < world.n_robots:
        raise ValueError(f"--id {args.id}: a {world.n_robots}-robot world has robots 0..{world.n_robots - 1} "
                         "(--robots sets the team's size)")
    return run_robot(args.id, learner_from_args(args, world.n_robots), args.seed, Keys(args.world),
                     connect_from_args(args), args.rounds,
                     tables=Path(args.tables) if args.tables else None,
                     save=Path(args.save.replace("{id}", str(args.id))) if args.save else None,
                     wait_timeout=args.wait_timeout, trace=not args.no_trace, keep_threshold=args.keep_actions,
                     world_config=world, overrides=overrides_from_args(args), body=args.backend,
                     body_options=_body_options(args),
                     zenoh_config=args.zenoh_config, team_timeout=args.team_timeout,
                     link=link_from_args(args, args.id), checkpoint_every=args.checkpoint_every,
                     step_messages=args.step_messages, mode=args.mode,
                     listen=args.listen or (["tcp/127.0.0.1:0"] if args.mode == "peer" else []),
                     camera_fix=not args.no_camera_fix)


def cmd_pioneer_emulator(args: argparse.Namespace) -> int:
    from protocol.signals import stop_on_signals
    from robot_agent.pioneer.emulator import ArcosEmulator

    stop = stop_on_signals()
    emu = ArcosEmulator(args.model, name=args.name, pose=_triple(args.pose, "--pose"))
    print(f"PTY {emu.port}", flush=True)
    stop.wait()
    emu.close()
    return 0


def _goal_switch(text: str | None) -> tuple[int, tuple[float, float]] | None:
    if not text:
        return None
    try:
        step, xy = text.split(":")
        x, y = (float(v) for v in xy.split(","))
    except ValueError:
        raise ValueError(f"--goal-switch {text!r}: expected STEP:X,Y") from None
    return int(step), (x, y)


def cmd_first_version(args: argparse.Namespace) -> int:
    from protocol.keys import DEFAULT_CONNECT, Keys
    from robot_agent.evolution.process import run_role

    return run_role(args.role, Keys(args.world), args.connect or [DEFAULT_CONNECT], robot_id=args.id,
                    n_robots=args.robots, seed=args.seed, max_steps=args.max_steps,
                    goal_switch=_goal_switch(args.goal_switch), search=args.search, hold=args.hold,
                    generations=args.generations, observed=args.observed)


def _add_robot(sub: argparse._SubParsersAction) -> None:
    from robot_agent.agent import STEP_MESSAGES
    from robot_agent.bodies import BODIES

    ro = sub.add_parser("robot", help="one robot agent process")
    zenoh_opts(ro)
    ro.add_argument("--id", type=int, required=True, help="position in the sequence, 0-based")
    link_opts(ro)
    ro.add_argument("--learner", default="sqkf", choices=LEARNERS, help="this robot's learner (every robot of a team uses the same)")
    learner_opts(ro)
    ro.add_argument("--rounds", type=int, default=1, help="rounds to play, then leave the team")
    ro.add_argument("--tables", help="start from tables exported by `sqkf train`")
    ro.add_argument("--save", help="write this robot's tables here when done ('{id}' becomes the robot id)")
    ro.add_argument("--checkpoint-every", type=int, default=0, metavar="N",
                    help="with --save: also write the tables every N rounds (atomically), so a killed robot "
                         "restarted with --tables FILE keeps what it learned")
    ro.add_argument("--wait-timeout", type=float, default=2.0, help="seconds before a sleeping robot re-asks the env")
    ro.add_argument("--team-timeout", type=float, default=60.0,
                    help="seconds to wait for the team to assemble, and for a lost env to come back")
    ro.add_argument("--no-trace", action="store_true", help="do not publish the trace of the RPCs served")
    ro.add_argument("--mode", default="client", choices=["client", "peer"],
                    help="client: every message goes through the env's router (default; its access rules see "
                         "everything); peer: robots also link to each other directly, for a trusted network")
    ro.add_argument("--listen", action="append", default=[],
                    help="peer mode: where this robot accepts its teammates' links (default tcp/127.0.0.1:0, this "
                         "host only; on a LAN e.g. tcp/0.0.0.0:0)")
    ro.add_argument("--step-messages", default="publish", choices=STEP_MESSAGES,
                    help="publish: the action list and this robot's action and readiness go one-way, the step "
                         "event acknowledging them (default); rpc: as the thesis's calls, each waiting for its reply")
    ro.add_argument("--keep-actions", type=float, metavar="THRESHOLD",
                    help="§6.4 policy: keep the previous push unless its reward fell below THRESHOLD")
    ro.add_argument("--backend", default="sim", choices=sorted(BODIES), help="who carries out the pushes")
    ro.add_argument("--port", help="pioneer: the serial port (e.g. /dev/ttyUSB0, or an emulator's pty)")
    ro.add_argument("--model", default="p3dx", choices=["p3dx", "p3at"], help="with --backend pioneer: which Pioneer")
    ro.add_argument("--mm-per-unit", type=float, default=10.0, help="pioneer: millimetres per world unit")
    ro.add_argument("--origin", default="0,0,0", help="pioneer: world pose x,y,theta of the odometry origin")
    ro.add_argument("--no-camera-fix", action="store_true",
                    help="pioneer: odometry only, even when the vision agent sees this robot's marker (by default "
                         "its estimates correct the odometry; without a camera nothing changes)")
    ro.add_argument("--arbitrate", action="store_true",
                    help="§2.5: hand decisions to the leader's planner (robot 0) when a local minimum is detected")
    world_opts(ro, max_steps=False)
    ro.set_defaults(func=cmd_robot)


def _add_first_version(sub: argparse._SubParsersAction) -> None:
    fv = sub.add_parser("first-version", help="the first-version system's agents (§3.3): world, learner, assistant")
    zenoh_opts(fv)
    fv.add_argument("role", choices=["world", "learner", "assistant"], help="which agent of §3.3 to run")
    fv.add_argument("--id", type=int, default=0, help="assistant: which robot")
    fv.add_argument("--robots", type=int, default=3, help="robots in the team")
    fv.add_argument("--seed", type=int, default=0, help="seed of the layouts and the learners' draws")
    fv.add_argument("--max-steps", type=int, default=400, help="step cap of a round")
    fv.add_argument("--goal-switch", help="world: STEP:X,Y moves the goal at that step (Fig 3.11: 40:385,60)")
    fv.add_argument("--search", action="store_true", help="world: the robots first wander to find the box (§3.3.3)")
    fv.add_argument("--hold", type=float, help="world: after this many seconds without a new command the robots "
                                               "keep executing the last one (§3.3.2.2)")
    fv.add_argument("--generations", type=int, default=15, help="learner: GA generations per decision")
    fv.add_argument("--observed", action="store_true",
                    help="world: the vision agent (sqkf vision --world-size 400,400) is the world-state source")
    fv.set_defaults(func=cmd_first_version)


def add_robot_commands(sub: argparse._SubParsersAction) -> None:
    _add_robot(sub)
    _add_first_version(sub)
    pe = sub.add_parser("pioneer-emulator", help="an ARCOS robot emulator on a pty (prints PTY <path>)")
    pe.add_argument("--model", default="p3dx", choices=["p3dx", "p3at"], help="which Pioneer to emulate")
    pe.add_argument("--name", default="sqkf-emulator", help="the robot name its SYNC reply gives")
    pe.add_argument("--pose", default="0,0,0", help="start pose x,y (mm), theta (rad)")
    pe.set_defaults(func=cmd_pioneer_emulator)
