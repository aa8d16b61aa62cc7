"""A LAN of network namespaces on this machine (issue #31), for the partition tests and the chaos
benchmark: a switch (a bridge in a namespace of
its own) and hosts, each a namespace with one veth link to the switch and an address in the
benchmarking range 198.18.0.0/15. A host's link is cut and restored at the switch's end, as a
robot driving behind a pillar loses its WiFi. Needs root (CI runs as root); everything made is
removed on `close`, and whatever an earlier run left behind under the same name first.

Each host is set up as `deploy/sysctl/90-sqkf-lan.conf` sets up a machine of the LAN: TCP's
retransmission back-off capped at `TCP_RTO_MAX_MS` (docs/faults-and-tls.md). ``rto_max_ms=None``
leaves the kernel's default (120 s), for the comparison."""

from __future__ import annotations

import os
import subprocess
from typing import Sequence

__all__ = ["NetLab", "NetLabUnavailable", "SUBNET", "TCP_RTO_MAX_MS"]

SUBNET = "198.18.0"  # host i is 198.18.0.i/24
TCP_RTO_MAX_MS = 1000  # what deploy/sysctl/90-sqkf-lan.conf sets (a test holds the two equal)
_RTO_MAX = "net/ipv4/tcp_rto_max_ms"  # Linux 6.15 and later; per network namespace


class NetLabUnavailable(RuntimeError):
    """Namespaces cannot be made here (not root, no `ip`, or a kernel without them)."""


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["ip", *args], capture_output=True, text=True, check=check, timeout=30)


class NetLab:
    """``hosts`` hosts numbered 1..hosts. Names carry this process's id, so parallel test workers
    each have their own LAN."""

    def __init__(self, hosts: int, tag: str = "", rto_max_ms: int | None = TCP_RTO_MAX_MS) -> None:
        if not 1 <= hosts <= 250:
            raise ValueError(f"hosts: 1..250, got {hosts}")
        if rto_max_ms is not None and not 1 <= rto_max_ms <= 120_000:
            raise ValueError(f"rto_max_ms: 1..120000 ms (the kernel's range) or None, got {rto_max_ms}")
        self.hosts, self.rto_max_ms = hosts, rto_max_ms
        self.prefix = f"sq{tag}{os.getpid() % 100000}"
        self.switch = f"{self.prefix}-sw"
        self._made: list[str] = []

    def host(self, i: int) -> str:
        return f"{self.prefix}-h{i}"

    @staticmethod
    def address(i: int) -> str:
        return f"{SUBNET}.{i}"

    def _port(self, i: int) -> str:  # the switch's end of host i's link (interface names: at most 15 bytes)
        return f"sw{i}"

    def open(self) -> "NetLab":
        try:
            self._clear_leftovers()
            self._namespace(self.switch)
            _ip("-n", self.switch, "link", "add", "br0", "type", "bridge")
            _ip("-n", self.switch, "link", "set", "br0", "up")
            for i in range(1, self.hosts + 1):
                ns = self.host(i)
                self._namespace(ns)
                _ip("link", "add", "eth0", "netns", ns, "type", "veth", "peer", "name", self._port(i),
                    "netns", self.switch)
                _ip("-n", self.switch, "link", "set", self._port(i), "master", "br0")
                _ip("-n", self.switch, "link", "set", self._port(i), "up")
                _ip("-n", ns, "addr", "add", f"{self.address(i)}/24", "dev", "eth0")
                _ip("-n", ns, "link", "set", "eth0", "up")
                self._cap_back_off(ns)
        except (OSError, subprocess.CalledProcessError) as exc:
            said = getattr(exc, "stderr", "") or str(exc)
            self.close()
            raise NetLabUnavailable(f"network namespaces cannot be made here: {said.strip()}") from None
        return self

    def _cap_back_off(self, ns: str) -> None:
        """Cap the host's TCP retransmission back-off: a link back after a few seconds is used
        again within the cap, not after a timer that has doubled past it (where the kernel has
        no such setting, the host keeps its default and `rto_capped` says so)."""
        if not self.rto_capped:
            return
        subprocess.run([*self.on_ns(ns), "sysctl", "-q", "-w", f"{_RTO_MAX.replace('/', '.')}={self.rto_max_ms}"],
                       capture_output=True, text=True, check=True, timeout=30)

    @property
    def rto_capped(self) -> bool:
        """Are the hosts' back-offs capped (asked for, and the kernel has the setting)?"""
        return self.rto_max_ms is not None and os.path.exists(f"/proc/sys/{_RTO_MAX}")

    def _namespace(self, name: str) -> None:
        _ip("netns", "add", name)
        self._made.append(name)
        _ip("-n", name, "link", "set", "lo", "up")

    def _clear_leftovers(self) -> None:
        listed = _ip("netns", "list", check=False).stdout.split()
        for name in listed:
            if name.startswith(f"{self.prefix}-"):
                _ip("netns", "del", name, check=False)

    def on(self, i: int) -> Sequence[str]:
        """The command prefix that runs a program on host ``i``."""
        return self.on_ns(self.host(i))

    @staticmethod
    def on_ns(ns: str) -> Sequence[str]:
        return ("ip", "netns", "exec", ns)

    def cut(self, i: int) -> None:
        """Host ``i``'s link goes down at the switch: its packets go nowhere, and nobody's reach it."""
        _ip("-n", self.switch, "link", "set", self._port(i), "down")

    def restore(self, i: int) -> None:
        _ip("-n", self.switch, "link", "set", self._port(i), "up")

    def close(self) -> None:
        """Remove every namespace made (their links go with them)."""
        for name in reversed(self._made):
            _ip("netns", "del", name, check=False)
        self._made.clear()

    def __enter__(self) -> "NetLab":
        return self.open()

    def __exit__(self, *exc: object) -> None:
        self.close()
