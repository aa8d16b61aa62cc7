"""A Ray cluster on this machine's loopback, started and stopped by this process: for the
tests, the cluster benchmark and a first try of ``--cluster`` on one machine.

Every port it opens is chosen free and bound to 127.0.0.1 (``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0``
keeps Ray from swapping loopback for the machine's network address), its files live in a
temporary folder of its own, and it carries a fresh token (Ray ≥ 2.61 requires one), so two of
them side by side, or one beside a real cluster, never meet.
"""

from __future__ import annotations

import contextlib
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import TracebackType

__all__ = ["LocalRayCluster", "free_ports"]

_PORT_FLAGS = ("--port", "--ray-client-server-port", "--node-manager-port", "--object-manager-port",
               "--dashboard-port", "--dashboard-agent-listen-port", "--dashboard-agent-grpc-port",
               "--metrics-export-port", "--runtime-env-agent-port")


def free_ports(n: int) -> list[int]:
    """``n`` distinct loopback ports free at this moment (held together while chosen)."""
    socks = []
    try:
        for _ in range(n):
            sock = socket.socket()
            sock.bind(("127.0.0.1", 0))
            socks.append(sock)
        return [s.getsockname()[1] for s in socks]
    finally:
        for s in socks:
            s.close()


class LocalRayCluster:
    """``with LocalRayCluster(cpus=2) as ray_head:`` a head whose raylet runs ``cpus`` workers;
    ``ray_head.address`` for ``--cluster``, ``ray_head.env`` for the processes that join it."""

    def __init__(self, cpus: int = 2, startup_timeout: float = 90.0, token: str | None = None) -> None:
        self.cpus = cpus
        self.startup_timeout = startup_timeout
        # a process keeps the first token it used: one that joins two heads in turn gives both the same
        self.env = {**os.environ, "RAY_AUTH_TOKEN": token or secrets.token_hex(16),
                    "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0", "RAY_USAGE_STATS_ENABLED": "0"}
        self.proc: subprocess.Popen[bytes] | None = None
        self.address = ""
        self.client_address = ""

    def __enter__(self) -> LocalRayCluster:
        self.folder = Path(tempfile.mkdtemp(prefix="ray-", dir="/tmp"))  # short: Ray's sockets live under it
        ports = free_ports(len(_PORT_FLAGS))
        self.address, self.client_address = f"127.0.0.1:{ports[0]}", f"ray://127.0.0.1:{ports[1]}"
        ray = Path(sys.executable).with_name("ray")
        cmd = [str(ray), "start", "--head", "--block", "--node-ip-address", "127.0.0.1", "--num-cpus", str(self.cpus),
               "--include-dashboard", "false", "--disable-usage-stats", "--temp-dir", str(self.folder / "t"),
               *(arg for flag, port in zip(_PORT_FLAGS, ports) for arg in (flag, str(port)))]
        self.log = self.folder / "head.log"
        with open(self.log, "wb") as out:
            self.proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, env=self.env,
                                         start_new_session=True)
        deadline = time.monotonic() + self.startup_timeout
        while b"Ray runtime started" not in self.log.read_bytes():
            if self.proc.poll() is not None or time.monotonic() > deadline:
                tail = self.log.read_text(errors="replace").strip().splitlines()[-3:]
                self.__exit__(None, None, None)
                raise RuntimeError(f"the local Ray head did not start: {' / '.join(tail)}")
            time.sleep(0.1)
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if self.proc is not None:
            if self.proc.poll() is None:
                self.proc.terminate()  # `ray start --block` stops what it started
                try:
                    self.proc.wait(30)
                except subprocess.TimeoutExpired:
                    self.proc.kill()
                    self.proc.wait()
            with contextlib.suppress(ProcessLookupError):  # a worker that outlived the head
                os.killpg(self.proc.pid, signal.SIGKILL)
        shutil.rmtree(self.folder, ignore_errors=True)
