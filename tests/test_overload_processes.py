"""Overload and resource safety with real processes and real Zenoh (issue #18): a client that
floods the env, or sends what no robot sends, gets answers and refusals, and nobody else waits
for it. The env is the thesis's env server (§6.3), which every robot's step goes through."""

from __future__ import annotations

import statistics
import subprocess
import sys
import threading
import time

import pytest
import zenoh

from protocol.codec import decode, encode
from protocol.models import EMPTY, ErrorKind, ErrorReply
from protocol.zenoh_transport import make_config
from waiting import wait_until


def _raw(endpoint: str) -> zenoh.Session:
    """A plain zenoh-python client session, as a user's script (or an attacker) would open one."""
    return zenoh.open(make_config("client", connect=[endpoint]))


class PoliteCaller:
    """Calls ``get_goal`` every 5 ms on its own session and keeps the round trips."""

    def __init__(self, session: zenoh.Session, key: str) -> None:
        self.session, self.key = session, key
        self.latencies_ms: list[float] = []
        self.failures = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            t0 = time.perf_counter()
            replies = list(self.session.get(self.key, payload=encode(EMPTY), timeout=5))
            if replies and replies[0].ok is not None:
                self.latencies_ms.append((time.perf_counter() - t0) * 1e3)
            else:
                self.failures += 1
            self._stop.wait(0.005)

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(10)


def test_a_burst_of_2000_queries_is_answered_within_2_s_and_a_polite_client_is_not_held_up(local_system):
    """2,000 get_obstacle_group queries sent at once from one session each get an answer or an
    `overloaded` refusal within 2 s, and another client's get_goal calls during the burst keep
    p99 under 50 ms (§6.3's env server, which every robot's calls go through)."""
    with local_system(3, start_robots=False, connect_session=False) as system:
        hostile, polite_session = _raw(system.endpoint), _raw(system.endpoint)
        try:
            polite = PoliteCaller(polite_session, system.keys.env_rpc("get_goal"))
            assert wait_until(lambda: len(polite.latencies_ms) >= 5, 10)
            before = len(polite.latencies_ms)
            t0 = time.perf_counter()
            pending = [hostile.get(system.keys.env_rpc("get_obstacle_group"), payload=encode(EMPTY), timeout=10)
                       for _ in range(2000)]
            answered, refused, silent = 0, [], 0
            for handler in pending:
                replies = list(handler)
                if not replies:
                    silent += 1
                elif replies[0].ok is not None:
                    answered += 1
                else:
                    refused.append(decode(replies[0].err.payload.to_bytes(), ErrorReply))
            elapsed = time.perf_counter() - t0
            polite.stop()
            during = polite.latencies_ms[before:]
        finally:
            hostile.close()
            polite_session.close()
    assert silent == 0 and answered + len(refused) == 2000
    assert answered > 0 and all(r.kind == ErrorKind.OVERLOADED for r in refused)
    assert elapsed < 2.0
    assert polite.failures == 0 and len(during) >= 3
    assert statistics.quantiles(during, n=100, method="inclusive")[98] < 50.0


def _second_env(endpoint: str, world: str) -> list[str]:
    return [sys.executable, "-m", "robot_agent.cli", "env", "--mode", "client", "--connect", endpoint,
            "--world", world, "--robots", "3"]


def test_a_second_env_for_a_live_world_exits_non_zero_naming_the_first(local_system):
    """One env server per world (§6.3: the env is the one synchronisation point): a second one,
    joining the first's network for the same world, refuses to start and says where the first is."""
    with local_system(3, start_robots=False, connect_session=False) as system:
        done = subprocess.run(_second_env(system.endpoint, system.keys.world), capture_output=True, text=True,
                              timeout=60)
    said = " ".join((done.stdout + done.stderr).split())
    assert done.returncode != 0
    assert f"world '{system.keys.world}' already has an env" in said and system.endpoint in said
    assert "Traceback" not in said


def test_an_env_for_another_world_on_the_same_network_starts(local_system):
    """The refusal is per world: a second world's env beside the first serves (DESIGN §5's worlds)."""
    with local_system(3, start_robots=False, connect_session=False) as system:
        proc = subprocess.Popen(_second_env(system.endpoint, system.keys.world + "b"), stdout=subprocess.PIPE,
                                text=True)
        try:
            line = proc.stdout.readline() if proc.stdout else ""
        finally:
            proc.terminate()
            proc.wait(20)
    assert line.startswith("READY")


@pytest.mark.parametrize("wire", ["publish", "rpc"])
def test_a_robot_that_ends_its_rounds_leaves_the_team_without_stalling_the_others(local_system, wire):
    """§2.8: a robot that stops leaves the team and the rest play on. One that ends its rounds
    says so (its status set to False) before the next round forms, so that round starts
    within 100 ms without it, instead of the others waiting for it to time out."""
    extra = [] if wire == "publish" else ["--step-messages", "rpc"]
    with local_system(3, rounds=2, max_steps=40, connect_session=False, quiet=True, robot_args=extra,
                      robot_extra={1: ["--rounds", "1"]}) as system:
        codes = system.wait_robots(300)
        steps = system.event_rows("StepEvent")
    assert codes == [0, 0, 0]
    last_of_first = max((r for r in steps if r["data"]["round"] == 0), key=lambda r: r["data"]["step"])
    second = sorted((r for r in steps if r["data"]["round"] == 1), key=lambda r: r["data"]["step"])
    assert second and all(1 not in r["data"]["members"] for r in second)
    assert second[0]["t"] - last_of_first["t"] < 0.1
