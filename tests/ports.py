"""A free loopback port for a test's own listener (the one way the tests choose ports)."""

from __future__ import annotations

from learning.training.cluster_local import free_ports

__all__ = ["free_port"]


def free_port() -> int:
    """A loopback port free at this moment."""
    return free_ports(1)[0]
