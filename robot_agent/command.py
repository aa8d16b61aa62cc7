"""``sqkf robot``: the robot agent's sub-command (argument parsing; the process is
`robot_agent.process`)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from learning.options import DEFAULT_LEARNER, LEARNERS, learner_from_args, learner_opts, overrides_from_args
from pioneer.command import pioneer_from_args, pioneer_opts
from transport.options import connect_from_args, endpoint, link_from_args, link_opts, positive, zenoh_opts
from world.options import world_from_args, world_opts

__all__ = ["add_robot_command"]


def _body_options(args: argparse.Namespace) -> dict[str, Any]:
    """What a hardware body backend is built from (the sim body needs nothing)."""
    if args.backend == "sim":
        return {}
    return pioneer_from_args(args)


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
                     camera_fix=not args.no_camera_fix, link_grace=args.link_grace)


def add_robot_command(sub: argparse._SubParsersAction) -> None:
    from robot_agent.agent import STEP_MESSAGES
    from robot_agent.bodies import BODIES

    from robot_agent.progress import SUMMARY_HELP

    ro = sub.add_parser("robot", help="one robot agent process", epilog=SUMMARY_HELP)
    team = ro.add_argument_group("its team and rounds")
    team.add_argument("--id", type=int, required=True, help="position in the sequence, 0-based")
    team.add_argument("--rounds", type=int, default=1, help="rounds to play, then leave the team")
    team.add_argument("--wait-timeout", type=float, default=2.0, help="seconds before a sleeping robot re-asks the env")
    team.add_argument("--team-timeout", type=float, default=60.0,
                      help="seconds to wait for the env at the start and for the team to assemble")
    team.add_argument("--link-grace", type=positive("seconds"), default=60.0, metavar="S",
                      help="seconds to wait for an env that stopped answering (a dropped link, an env restarting): "
                           "the robot keeps its tables and its place, then rejoins; after S it writes --save and "
                           "exits with code 3")
    world_opts(team, max_steps=False)

    mind = ro.add_argument_group("its learner and tables")
    mind.add_argument("--learner", default=DEFAULT_LEARNER, choices=LEARNERS,
                      help="this robot's learner (every robot of a team uses the same; loaded --tables name theirs)")
    learner_opts(mind)
    mind.add_argument("--tables", help="start from tables exported by `sqkf train` or `sqkf run --save`")
    mind.add_argument("--save", help="write this robot's tables here when done or stopped ('{id}' becomes the id)")
    mind.add_argument("--checkpoint-every", type=int, default=0, metavar="N",
                      help="with --save: also write the tables every N rounds (atomically), so a killed robot "
                           "restarted with --tables FILE keeps what it learned")
    mind.add_argument("--keep-actions", type=float, metavar="THRESHOLD",
                      help="§6.4 policy: keep the previous push unless its reward fell below THRESHOLD")
    mind.add_argument("--arbitrate", action="store_true",
                      help="§2.5: hand decisions to the leader's planner (robot 0) when a local minimum is detected")

    net = ro.add_argument_group("its link to the env and the team")
    zenoh_opts(net)
    net.add_argument("--mode", default="client", choices=["client", "peer"],
                     help="client: every message goes through the env's router (default; its access rules see "
                          "everything); peer: robots also link to each other directly, for a trusted network")
    net.add_argument("--listen", action="append", default=[], type=endpoint, metavar="ENDPOINT",
                     help="peer mode: where this robot accepts its teammates' links (default tcp/127.0.0.1:0, this "
                          "host only; on a LAN e.g. tcp/0.0.0.0:0)")
    net.add_argument("--step-messages", default="publish", choices=STEP_MESSAGES,
                     help="publish: the action list and this robot's action and readiness go one-way, the step "
                          "event acknowledging them (default); rpc: as the thesis's calls, each waiting for its reply")
    net.add_argument("--no-trace", action="store_true", help="do not publish the trace of the RPCs served")
    link_opts(net)

    body = ro.add_argument_group("its body (sim, or a Pioneer over ARCOS)")
    body.add_argument("--backend", default="sim", choices=sorted(BODIES), help="who carries out the pushes")
    pioneer_opts(body)
    body.add_argument("--no-camera-fix", action="store_true",
                      help="pioneer: odometry only, even when the vision agent sees this robot's marker (by default "
                           "its estimates correct the odometry; without a camera nothing changes)")
    ro.set_defaults(func=cmd_robot)
