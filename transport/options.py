"""How a command names its link: where its Zenoh session goes (``--world``, ``--connect``,
``--zenoh-config``) and how its RPCs behave on the way (``--rpc-timeout``, ``--rpc-retries``,
``--faults``), and the `LinkOptions` they make."""

from __future__ import annotations

import argparse
import math
from typing import TYPE_CHECKING, Callable

if TYPE_CHECKING:  # the parsers are built before anything heavy loads: `--help` stays fast
    from transport.faults import LinkOptions

__all__ = ["zenoh_opts", "link_opts", "link_from_args", "connect_from_args", "endpoint", "ENDPOINT_PROTOCOLS",
           "positive"]

# Zenoh's link protocols whose address is HOST:PORT, and those whose address is a path or a name
IP_PROTOCOLS = ("tcp", "udp", "tls", "quic", "ws")
ENDPOINT_PROTOCOLS = (*IP_PROTOCOLS, "unixsock-stream", "unixpipe", "serial", "vsock")


def positive(what: str) -> Callable[[str], float]:
    """An argparse type: a finite number > 0 of ``what`` ("seconds", "steps a second")."""
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number of {what}") from None
        if not (math.isfinite(value) and value > 0):
            raise argparse.ArgumentTypeError(f"{text!r}: {what} must be a positive number")
        return value
    return parse


def endpoint(text: str) -> str:
    """An argparse type: a Zenoh endpoint, ``PROTOCOL/ADDRESS`` (``tcp/192.168.1.20:7447``),
    checked here so that a mistyped one is said in one line, before Zenoh sees it."""
    proto, slash, rest = text.partition("/")
    address = rest.split("?", 1)[0].split("#", 1)[0]
    example = "e.g. tcp/127.0.0.1:7447"
    if not slash or proto not in ENDPOINT_PROTOCOLS:
        said = f"unknown protocol {proto!r}" if slash else "no protocol"
        raise argparse.ArgumentTypeError(f"{text!r}: {said}; an endpoint is PROTOCOL/ADDRESS with PROTOCOL one of "
                                         f"{', '.join(ENDPOINT_PROTOCOLS)} ({example})")
    if not address:
        raise argparse.ArgumentTypeError(f"{text!r}: no address after {proto}/ ({example})")
    if proto in IP_PROTOCOLS:
        host, colon, port = address.rpartition(":")
        if not colon or not host or host in ("[", "[]"):
            raise argparse.ArgumentTypeError(f"{text!r}: a {proto} address is HOST:PORT ({example})")
        if not port.isdigit() or not 0 <= int(port) <= 65535:
            raise argparse.ArgumentTypeError(f"{text!r}: port {port!r} is not a number 0-65535 ({example})")
    return text


def zenoh_opts(sp: argparse._ActionsContainer) -> None:
    sp.add_argument("--world", default="default", help="namespace: experiments sharing a LAN use different ones")
    sp.add_argument("--connect", action="append", default=[], type=endpoint, metavar="ENDPOINT",
                    help="Zenoh endpoint to connect to, repeatable (default: tcp/127.0.0.1:7447, the local env, "
                         "unless --zenoh-config names endpoints)")
    sp.add_argument("--zenoh-config", help="a Zenoh JSON5 config file (see deploy/); --connect overrides its endpoints")


def link_opts(sp: argparse._ActionsContainer) -> None:
    sp.add_argument("--rpc-timeout", type=float, default=2.0, help="seconds an RPC waits for its reply")
    sp.add_argument("--rpc-retries", type=int, default=2, help="times an RPC with no reply is sent again")
    sp.add_argument("--faults", metavar="SPEC",
                    help="inject faults into what this process sends, e.g. drop=0.05,delay=0.1,duplicate=0.01,"
                         "reorder=0.01,delay_ms=20 (§1.2: the channel as a disturbance)")
    sp.add_argument("--fault-seed", type=int, default=None, help="seed of the fault draws (default: --seed)")


def link_from_args(args: argparse.Namespace, salt: int) -> "LinkOptions":
    """The process's link options; each process draws its own faults (seed + salt)."""
    from transport.faults import FaultSpec, LinkOptions

    base = args.seed if args.fault_seed is None else args.fault_seed
    return LinkOptions(rpc_timeout=args.rpc_timeout, rpc_retries=args.rpc_retries,
                       faults=FaultSpec.parse(args.faults) if args.faults else None, fault_seed=base * 7919 + salt)


def connect_from_args(args: argparse.Namespace) -> list[str]:
    """``--connect``, else the local env's endpoint unless a Zenoh config file says where to go."""
    from protocol.keys import DEFAULT_CONNECT

    return args.connect or ([] if getattr(args, "zenoh_config", None) else [DEFAULT_CONNECT])
