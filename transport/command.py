"""``sqkf security`` and ``sqkf router``: setting up a site (mutual TLS configs, a standalone
Zenoh router; deploy/)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from transport.options import endpoint

__all__ = ["add_site_commands"]


def cmd_security(args: argparse.Namespace) -> int:
    """Write a Zenoh config for mutual TLS (and, for the env, the access rules); see deploy/tls/."""
    from transport.security import client_tls_config, env_tls_config
    from transport.files import atomic_write_bytes

    certs = Path(args.certs)
    if args.role == "env":
        cfg = env_tls_config(certs, args.robots, listen=args.listen or ["tls/0.0.0.0:7447"], world=args.world,
                             observers=args.observer or ["monitor"], vision=args.vision or ["vision"])
        name = "env"
    else:
        if args.role == "robot" and args.id is None:
            raise ValueError("security config robot: --id is required (the certificate is robot-<id>)")
        name = f"robot-{args.id}" if args.role == "robot" else (args.name or args.role)
        cfg = client_tls_config(certs, name, connect=args.connect or ["tls/127.0.0.1:7447"])
    missing = [f for f in ("ca.pem", f"{name}.pem", f"{name}.key") if not (certs / f).is_file()]
    if missing:
        raise ValueError(f"--certs {certs}: missing {', '.join(missing)} (make them with deploy/tls/make-certs.sh)")
    atomic_write_bytes(Path(args.out), (json.dumps(cfg, indent=2) + "\n").encode())
    print(f"wrote {args.out} ({args.role} {name})")
    return 0


def cmd_router(args: argparse.Namespace) -> int:
    """A bare Zenoh router session (zenohd is not on PyPI): the hub of a larger site."""
    from transport.signals import stop_on_signals
    from transport.zenoh_session import ZenohTransport

    stop = stop_on_signals()
    transport = ZenohTransport.open("router", listen=args.listen or ["tcp/0.0.0.0:7447"], connect=args.connect,
                                    admin=True, config_file=args.zenoh_config)
    try:
        print("READY " + " ".join(transport.router_locators()), flush=True)
        stop.wait()
    finally:
        transport.close()
    return 0


def add_site_commands(sub: argparse._SubParsersAction) -> None:
    se = sub.add_parser("security", help="Zenoh configs for mutual TLS and access control (deploy/tls/)")
    se.add_argument("action", choices=["config"], help="what to do: write a config")
    se.add_argument("role", choices=["env", "robot", "vision", "observer"], help="whose config to write")
    se.add_argument("--certs", required=True, help="the folder deploy/tls/make-certs.sh wrote")
    se.add_argument("--out", required=True, help="the JSON5 config file to write")
    se.add_argument("--id", type=int, help="robot: its id (its certificate is robot-<id>)")
    se.add_argument("--name", help="vision/observer: its certificate's name (default: vision / observer)")
    se.add_argument("--robots", type=int, default=3, help="env: robots 0..N-1 get access rules")
    se.add_argument("--world", default="*", help="env: the world the rules cover (* for any)")
    se.add_argument("--listen", action="append", default=[], type=endpoint, metavar="ENDPOINT", help="env: tls/ endpoint (default tls/0.0.0.0:7447)")
    se.add_argument("--connect", action="append", default=[], type=endpoint, metavar="ENDPOINT", help="clients: the env's tls/ endpoint")
    se.add_argument("--observer", action="append", default=[], help="env: an observer's certificate name")
    se.add_argument("--vision", action="append", default=[], help="env: a vision agent's certificate name")
    se.set_defaults(func=cmd_security)

    rt = sub.add_parser("router", help="a standalone Zenoh router (for the router set-up in deploy/)")
    rt.add_argument("--listen", action="append", default=[], type=endpoint, metavar="ENDPOINT", help="endpoint to listen on, repeatable (default tcp/0.0.0.0:7447)")
    rt.add_argument("--connect", action="append", default=[], type=endpoint, metavar="ENDPOINT", help="another router to connect to, repeatable")
    rt.add_argument("--zenoh-config", help="a Zenoh JSON5 config file (see deploy/); --listen/--connect override")
    rt.set_defaults(func=cmd_router)
