"""The option groups several ``sqkf`` sub-commands share, and what each command reads from them."""

from __future__ import annotations

import argparse
from typing import Any

from env_service.command import world_from_args  # the world the options name; the env's command owns it

__all__ = ["world_opts", "learner_opts", "zenoh_opts", "link_opts", "world_from_args", "learner_from_args",
           "overrides_from_args", "link_from_args", "connect_from_args"]


# every learner `--learner` accepts: the kinds and the named readings of `robot_agent.training.variants`
# (written out so that `--help` need not load the learners; a test holds the two to each other)
LEARNERS = ("independent", "team", "sqkf", "hysteretic", "lenient", "distributed", "vdn", "iqkf", "sqkf+planner",
            "sqkf-state", "sequential")


def world_opts(sp: argparse.ArgumentParser, seed: int | None = 0, max_steps: bool = True) -> None:
    """``max_steps=False`` for a command that does not run rounds itself (a robot: the env caps them)."""
    sp.add_argument("--world-config", help="JSON file of WorldConfig fields")
    sp.add_argument("--robots", type=int, help="number of robots (default 3)")
    if max_steps:
        sp.add_argument("--max-steps", type=int, help="step cap per round (default 5000)")
    sp.add_argument("--seed", type=int, default=seed, help="seed of the layouts and the learners' draws")


def learner_opts(sp: argparse.ArgumentParser) -> None:
    sp.add_argument("--learner-config", metavar="FILE.json",
                    help="learner parameters: {field: value}, or {\"sqkf\": {…}} for one learner (README)")


def zenoh_opts(sp: argparse.ArgumentParser) -> None:
    sp.add_argument("--world", default="default", help="namespace: experiments sharing a LAN use different ones")
    sp.add_argument("--connect", action="append", default=[], help="Zenoh endpoint to connect to (repeatable)")
    sp.add_argument("--zenoh-config", help="a Zenoh JSON5 config file (see deploy/); --connect overrides its endpoints")


def link_opts(sp: argparse.ArgumentParser) -> None:
    sp.add_argument("--rpc-timeout", type=float, default=2.0, help="seconds an RPC waits for its reply")
    sp.add_argument("--rpc-retries", type=int, default=2, help="times an RPC with no reply is sent again")
    sp.add_argument("--faults", metavar="SPEC",
                    help="inject faults into what this process sends, e.g. drop=0.05,delay=0.1,duplicate=0.01,"
                         "reorder=0.01,delay_ms=20 (§1.2: the channel as a disturbance)")
    sp.add_argument("--fault-seed", type=int, default=None, help="seed of the fault draws (default: --seed)")


def learner_from_args(args: argparse.Namespace, n_robots: int, **overrides: Any) -> Any:
    """The learner the command line names: its variant, then ``--learner-config``, then ``--arbitrate``,
    then ``overrides``."""
    from robot_agent.training.variants import learner_config, read_learner_config

    if getattr(args, "arbitrate", False):
        overrides = {"arbitrate": True, **overrides}
    return learner_config(args.learner, n_robots, read_learner_config(getattr(args, "learner_config", None)),
                          **overrides)


def overrides_from_args(args: argparse.Namespace) -> dict[str, Any]:
    """The learner fields the command line sets explicitly (over the parameters of loaded tables)."""
    from robot_agent.training.variants import given_fields, read_learner_config

    over = given_fields(read_learner_config(getattr(args, "learner_config", None)), args.learner)
    if getattr(args, "arbitrate", False):
        over["arbitrate"] = True
    return over


def link_from_args(args: argparse.Namespace, salt: int) -> Any:
    """The process's link options; each process draws its own faults (seed + salt)."""
    from protocol.faults import FaultSpec, LinkOptions

    base = args.seed if args.fault_seed is None else args.fault_seed
    return LinkOptions(rpc_timeout=args.rpc_timeout, rpc_retries=args.rpc_retries,
                       faults=FaultSpec.parse(args.faults) if args.faults else None, fault_seed=base * 7919 + salt)


def connect_from_args(args: argparse.Namespace) -> list[str]:
    """``--connect``, else the local env's endpoint unless a Zenoh config file says where to go."""
    from protocol.keys import DEFAULT_CONNECT

    return args.connect or ([] if getattr(args, "zenoh_config", None) else [DEFAULT_CONNECT])
