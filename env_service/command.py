"""``sqkf env``: the env service's sub-command (argument parsing; the process is
`env_service.process`)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from transport.options import endpoint, link_from_args, link_opts, zenoh_opts
from world.options import world_from_args, world_opts

__all__ = ["add_env_command"]


def _steps_per_second(text: str) -> float:
    try:
        rate = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of steps a second") from None
    if not (math.isfinite(rate) and rate > 0):
        raise argparse.ArgumentTypeError(f"{text!r}: steps a second must be a positive number")
    return rate


def _cmd_env(args: argparse.Namespace) -> int:
    from env_service.process import run_env
    from protocol.keys import DEFAULT_CONNECT, Keys

    listen = args.listen
    if not listen and not args.zenoh_config and args.mode == "router":
        listen = [DEFAULT_CONNECT]  # this host only, unless told otherwise (--listen tcp/0.0.0.0:7447 for a LAN)
    return run_env(world_from_args(args), args.seed, Keys(args.world), listen, args.connect, mode=args.mode,
                   trace=not args.no_trace, event_log=Path(args.events) if args.events else None,
                   zenoh_config=args.zenoh_config, observed=args.observed, link=link_from_args(args, 1000),
                   pace=args.pace)


def add_env_command(sub: argparse._SubParsersAction) -> None:
    en = sub.add_parser("env", help="the env / synchronisation service (Zenoh router: the rendezvous)")
    zenoh_opts(en)
    en.add_argument("--listen", action="append", default=[], type=endpoint, metavar="ENDPOINT",
                    help="endpoint to listen on (default tcp/127.0.0.1:7447; tcp/0.0.0.0:7447 for a LAN)")
    en.add_argument("--mode", default="router", choices=["router", "peer", "client"],
                    help="router: the env is the rendezvous (default); client/peer: join a standalone `sqkf router`")
    en.add_argument("--events", help="also append every step/round event to this JSONL file")
    en.add_argument("--no-trace", action="store_true", help="do not publish the trace of the RPCs served")
    en.add_argument("--observed", action="store_true",
                    help="take the box pose from the vision agent (vision/poses) instead of the env's own state")
    en.add_argument("--pace", type=_steps_per_second, metavar="STEPS_PER_S",
                    help="at most this many team steps a second (default: as fast as the team goes): the pace of "
                         "real pushes, or one a person watching the monitor can follow")
    link_opts(en)
    world_opts(en)
    en.set_defaults(func=_cmd_env)
