"""``sqkf env``: the env service's sub-command (argument parsing; the process is
`env_service.process`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from transport.options import endpoint, link_from_args, link_opts, positive, zenoh_opts
from world.options import world_from_args, world_opts

__all__ = ["add_env_command"]


def _cmd_env(args: argparse.Namespace) -> int:
    from env_service.process import run_env
    from protocol.keys import DEFAULT_CONNECT, Keys

    listen = args.listen
    if not listen and not args.zenoh_config and args.mode == "router":
        listen = [DEFAULT_CONNECT]  # this host only, unless told otherwise (--listen tcp/0.0.0.0:7447 for a LAN)
    return run_env(world_from_args(args), args.seed, Keys(args.world), listen, args.connect, mode=args.mode,
                   trace=not args.no_trace, event_log=Path(args.events) if args.events else None,
                   zenoh_config=args.zenoh_config, observed=args.observed, link=link_from_args(args, 1000),
                   pace=args.pace, rejoin_at=args.rejoin_at)


def add_env_command(sub: argparse._SubParsersAction) -> None:
    en = sub.add_parser("env", help="the env / synchronisation service (Zenoh router: the rendezvous)")
    zenoh_opts(en)
    en.add_argument("--listen", action="append", default=[], type=endpoint, metavar="ENDPOINT",
                    help="endpoint to listen on (default tcp/127.0.0.1:7447; tcp/0.0.0.0:7447 for a LAN)")
    en.add_argument("--mode", default="router", choices=["router", "peer", "client"],
                    help="router: the env is the rendezvous (default); client/peer: join a standalone `sqkf router`")
    en.add_argument("--events", metavar="FILE",
                    help="append every event to this JSONL file before it goes out; an env started again on the "
                         "same file goes on with the round after the last one logged")
    en.add_argument("--rejoin-at", default="round", choices=["round", "step"],
                    help="when a robot that left (it died or its link dropped) and registered again takes part: "
                         "from the next round (default: rounds are played whole) or from the next step")
    en.add_argument("--no-trace", action="store_true", help="do not publish the trace of the RPCs served")
    en.add_argument("--observed", action="store_true",
                    help="take the box pose from the vision agent (vision/poses) instead of the env's own state")
    en.add_argument("--pace", type=positive("steps a second"), metavar="STEPS_PER_S",
                    help="at most this many team steps a second (default: as fast as the team goes): the pace of "
                         "real pushes, or one a person watching the monitor can follow")
    link_opts(en)
    world_opts(en)
    en.set_defaults(func=_cmd_env)
