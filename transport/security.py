"""Zenoh configs for a LAN deployment with mutual TLS and access control (issue #9 item 5).

The env's session is the router every robot, vision agent and monitor connects to
(docs/architecture.md §5), so its access-control rules are the whole policy. Subjects are matched by
the common name of their client certificate (`deploy/tls/make-certs.sh`): ``robot-<id>``,
``vision``, and observer names such as ``monitor``. What each may do:

- robot-<id>: serve and answer only under ``robot/<id>/rpc``, publish only its own state,
  trace and step report (``env/report/<id>``) and action lists to its peers
  (``robot/*/actions``), and see its world's subscriptions (a Zenoh publisher stops sending
  while it knows of no matching subscriber: without them only its first message got through),
  declare only its own liveliness token, call the env's read-only methods and
  its robot-scoped ones on its own key only (``env/rpc/<method>/robot/<id>``, where the env
  refuses another robot's id), call its peers, and receive the env's events. It cannot
  place the box (``set_box_pose``), wake the team or clear its readiness.
- vision: publish pose estimates and its token; read the world.
- observers: read everything, call the env's read-only methods, publish nothing.

Everything else is denied (``default_permission: deny``). The env's own session is the
router and is not filtered, so only the env sets box poses and publishes step events.
Rules name their world (``*`` for any); key expressions follow `protocol.keys`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

from transport.limits import with_limits
from protocol.interfaces import ENV_INTERFACE, ROBOT_INTERFACE

__all__ = ["access_control", "env_tls_config", "client_tls_config", "OBSERVER_ENV_METHODS"]

OBSERVER_ENV_METHODS = tuple(m.name for m in ENV_INTERFACE.methods if m.read_only)
_OBSERVER_ROBOT_METHODS = tuple(m.name for m in ROBOT_INTERFACE.methods if m.read_only)
_ALL_MESSAGES = ("put", "delete", "declare_subscriber", "query", "reply", "declare_queryable", "liveliness_token",
                 "liveliness_query", "declare_liveliness_subscriber")


def _rule(rule_id: str, flow: str, messages: Sequence[str], keys: Sequence[str]) -> dict[str, Any]:
    unknown = set(messages) - set(_ALL_MESSAGES)
    if unknown:
        raise ValueError(f"rule {rule_id}: unknown message kinds {sorted(unknown)}")
    return {"id": rule_id, "permission": "allow", "flows": [flow], "messages": list(messages),
            "key_exprs": list(keys)}


def _robot_rules(root: str, robot_id: int) -> list[dict[str, Any]]:
    own = f"{root}/robot/{robot_id}"
    # robot-scoped methods only on its own key (the env refuses another robot_id there); the rest
    # are the read-only methods, so a robot can neither place the box nor wake or reset the team
    env_calls = [*(f"{root}/env/rpc/{m}" for m in OBSERVER_ENV_METHODS),
                 *(f"{root}/env/rpc/{m.name}/robot/{robot_id}" for m in ENV_INTERFACE.methods if m.robot_scoped)]
    p = f"robot-{robot_id}"
    published = [f"{own}/state", f"{root}/trace/robot/{robot_id}", f"{root}/env/report/{robot_id}",
                 f"{root}/robot/*/actions"]
    return [
        _rule(f"{p}-serve", "ingress", ["declare_queryable", "reply"], [f"{own}/rpc/**"]),
        _rule(f"{p}-publish", "ingress", ["put"], published),
        # a publisher sends only while it knows of a matching subscriber, and a subscriber declares its
        # own key expression (the env's env/report/*, a monitor's sqkf/<world>/**): a robot sees every
        # subscription in its world, which tells it what is listened to, not what is said
        _rule(f"{p}-see-subscribers", "egress", ["declare_subscriber"], [f"{root}/**"]),
        _rule(f"{p}-token", "ingress", ["liveliness_token"], [f"{root}/alive/robot/{robot_id}"]),
        _rule(f"{p}-call", "ingress", ["query"], [*env_calls, f"{root}/robot/*/rpc/*"]),
        _rule(f"{p}-listen", "ingress", ["declare_subscriber"], [f"{root}/env/events", f"{own}/actions"]),
        _rule(f"{p}-presence", "ingress", ["declare_liveliness_subscriber", "liveliness_query"], [f"{root}/alive/**"]),
        _rule(f"{p}-receive", "egress", ["put"], [f"{root}/env/events", f"{own}/actions"]),
        _rule(f"{p}-be-called", "egress", ["query"], [f"{own}/rpc/*"]),
        _rule(f"{p}-answers", "egress", ["reply"], [f"{root}/env/rpc/**", f"{root}/robot/*/rpc/*"]),
        _rule(f"{p}-see-presence", "egress", ["liveliness_token"], [f"{root}/alive/**"]),
    ]


def _reader_rules(root: str, name: str) -> list[dict[str, Any]]:
    return [
        _rule(f"{name}-subscribe", "ingress", ["declare_subscriber"], [f"{root}/**"]),
        _rule(f"{name}-presence", "ingress", ["declare_liveliness_subscriber", "liveliness_query"],
              [f"{root}/alive/**"]),
        _rule(f"{name}-ask", "ingress", ["query"], [*(f"{root}/env/rpc/{m}" for m in OBSERVER_ENV_METHODS),
                                                    *(f"{root}/robot/*/rpc/{m}" for m in _OBSERVER_ROBOT_METHODS)]),
        _rule(f"{name}-receive", "egress", ["put"], [f"{root}/**"]),
        _rule(f"{name}-answers", "egress", ["reply"], [f"{root}/env/rpc/*", f"{root}/robot/*/rpc/*"]),
        _rule(f"{name}-see-presence", "egress", ["liveliness_token"], [f"{root}/alive/**"]),
    ]


def access_control(n_robots: int, world: str = "*", observers: Sequence[str] = ("monitor",),
                   vision: Sequence[str] = ("vision",)) -> dict[str, Any]:
    """The env router's ``access_control`` block for robots 0..n−1, the vision agents and
    the observers named (their certificates' common names)."""
    if not 1 <= n_robots <= 999:
        raise ValueError(f"n_robots: {n_robots} outside 1..999")
    if not world or "/" in world or any(c in world for c in "?#$"):
        raise ValueError(f"world: {world!r} is not one key chunk")
    root = f"sqkf/{world}"
    rules: list[dict[str, Any]] = []
    subjects: list[dict[str, Any]] = []
    policies: list[dict[str, Any]] = []

    def grant(subject: str, names: Sequence[str], granted: list[dict[str, Any]]) -> None:
        rules.extend(granted)
        subjects.append({"id": subject, "cert_common_names": list(names)})
        policies.append({"id": f"{subject}-policy", "rules": [r["id"] for r in granted], "subjects": [subject]})

    for i in range(n_robots):
        grant(f"robot-{i}", [f"robot-{i}"], _robot_rules(root, i))
    for name in vision:
        grant(name, [name], [*_reader_rules(root, name),
                             _rule(f"{name}-publish", "ingress", ["put"], [f"{root}/vision/poses"]),
                             _rule(f"{name}-see-subscribers", "egress", ["declare_subscriber"], [f"{root}/**"]),
                             _rule(f"{name}-token", "ingress", ["liveliness_token"], [f"{root}/alive/vision"])])
    for name in observers:
        grant(name, [name], _reader_rules(root, name))
    ids = [s["id"] for s in subjects]
    if len(set(ids)) != len(ids):
        raise ValueError(f"subjects: a name is given twice ({ids})")
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects,
            "policies": policies}


def _tls(certs: Path, name: str, side: str) -> dict[str, Any]:
    certs = Path(certs)
    return {"root_ca_certificate": str(certs / "ca.pem"), "enable_mtls": True,
            f"{side}_private_key": str(certs / f"{name}.key"), f"{side}_certificate": str(certs / f"{name}.pem")}


def env_tls_config(certs: Path, n_robots: int, listen: Sequence[str] = ("tls/0.0.0.0:7447",), world: str = "*",
                   observers: Sequence[str] = ("monitor",), vision: Sequence[str] = ("vision",),
                   name: str = "env") -> dict[str, Any]:
    """The env's Zenoh config: a router listening on TLS only, mutual TLS, the access rules."""
    bad = [e for e in listen if not e.startswith("tls/")]
    if bad:
        raise ValueError(f"listen: {bad} are not tls/ endpoints (a TLS-only env listens on nothing else)")
    return with_limits({"mode": "router", "listen": {"endpoints": list(listen)}, "connect": {"endpoints": []},
                        "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
                        "transport": {"link": {"protocols": ["tls"], "tls": _tls(certs, name, "listen")}},
                        "access_control": access_control(n_robots, world, observers, vision)})


def client_tls_config(certs: Path, name: str, connect: Sequence[str] = ("tls/127.0.0.1:7447",)) -> dict[str, Any]:
    """A robot's, vision agent's or monitor's config: a client that shows its certificate."""
    bad = [e for e in connect if not e.startswith("tls/")]
    if bad:
        raise ValueError(f"connect: {bad} are not tls/ endpoints")
    return with_limits({"mode": "client", "connect": {"endpoints": list(connect), "timeout_ms": 10000},
                        "scouting": {"multicast": {"enabled": False}},
                        "transport": {"link": {"protocols": ["tls"], "tls": _tls(certs, name, "connect")}}})

