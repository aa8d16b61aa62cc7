"""The resource limits every Zenoh session of ours runs with (issue #18), in one place: the
sessions `make_config` builds, the configs `sqkf security config` writes, and `deploy/`'s
files (a test holds them to these values).

Zenoh reassembles a message in full before any callback of ours sees it, so our codec's
1 MiB limit alone let a client make the env hold many 2 MiB messages. The receive side's
``max_message_size`` is meant to refuse a larger one while its fragments arrive; measured in
zenoh 1.10.2 it drops only a session's first (unanswered), so `ZenohTransport` also refuses
an oversized request before copying it (docs/faults-and-tls.md, "Overload and resource limits"). The rest bound what
a crowd of clients can make a process hold: how many sessions and half-open connections it
keeps, and how long a blocked send may wait before its link is closed.
"""

from __future__ import annotations

from typing import Any

from protocol.codec import MAX_PAYLOAD

__all__ = ["ZENOH_LIMITS", "with_limits"]

# key path in a Zenoh config → value; every process, every mode
ZENOH_LIMITS: dict[str, Any] = {
    # our largest message plus room for Zenoh's own headers; larger ones are dropped before reassembly
    "transport/link/rx/max_message_size": MAX_PAYLOAD + (64 << 10),
    "transport/unicast/max_sessions": 256,  # robots, vision agents, monitors and recorders of a site, with room
    "transport/unicast/accept_pending": 32,  # connections still in their handshake
    "transport/unicast/accept_timeout": 5000,  # ms for a handshake; a silent connection is dropped after it
    "transport/link/tx/queue/congestion_control/block/wait_before_close": 5_000_000,  # µs: a stuck peer is let go
}


def with_limits(config: dict[str, Any]) -> dict[str, Any]:
    """``config`` (a Zenoh config as nested dicts) with every limit set where it sets none."""
    out = dict(config)
    for path, value in ZENOH_LIMITS.items():
        node = out
        *parents, leaf = path.split("/")
        for part in parents:
            child = node.get(part)
            node[part] = child = dict(child) if isinstance(child, dict) else {}
            node = child
        node.setdefault(leaf, value)
    return out
