"""Overload and resource safety with real processes and real Zenoh (issue #18): a client that
floods the env, or sends what no robot sends, gets answers and refusals, and nobody else waits
for it. The env is the thesis's env server (§6.3), which every robot's step goes through."""

from __future__ import annotations

import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import zenoh

from protocol.codec import decode, encode
from protocol.models import EMPTY, ErrorKind, ErrorReply
from transport.zenoh_session import make_config
from ports import free_port
from waiting import wait_until
from repo_paths import PROCS


def _raw(endpoint: str) -> zenoh.Session:
    """A plain zenoh-python client session, as a user's script (or an attacker) would open one."""
    return zenoh.open(make_config("client", connect=[endpoint]))


def _calls(path: Path) -> list[tuple[float, float, bool]]:
    """The polite caller's calls so far: (sent, answered, ok), CLOCK_MONOTONIC seconds."""
    rows = [line.split() for line in path.read_text().splitlines() if line.count(" ") == 2]
    return [(float(a), float(b), c == "1") for a, b, c in rows]


def test_a_burst_of_2000_queries_is_answered_and_a_polite_client_is_not_held_up(local_system, tmp_path):
    """2,000 get_obstacle_group queries sent at once from one session each get an answer or an
    `overloaded` refusal, and another client's get_goal calls during the burst are not queued
    behind it (§6.3's env server, which every robot's calls go through): it gets at least three
    answers while the burst is still being answered, and its median round trip then is under a
    quarter of the burst's own duration. A client queued behind the burst would wait for the rest
    of it on its first call, so it would get one answer or two inside the burst, each late. The
    median, not the p99, because a dozen calls of a burst of a tenth of a second have one
    scheduler stall on a loaded two-core machine (70 ms, seen in CI), and with so few calls the
    p99 is that one call. Both sides slow alike under load, so the comparison holds; the figures on
    a quiet machine (p99 about 45 ms) are the soak benchmark's. The polite client is a process of
    its own, so the test's own work on the burst does not hold it up."""
    with local_system(3, start_robots=False, connect_session=False) as system:
        log = tmp_path / "polite.txt"
        polite = subprocess.Popen([sys.executable, str(PROCS / "polite_caller.py"), system.endpoint,
                                   system.keys.env_rpc("get_goal"), str(log)])
        hostile = None
        try:
            assert wait_until(lambda: log.exists() and len(_calls(log)) >= 5, 30), "the polite client never got in"
            hostile = _raw(system.endpoint)
            t0 = time.monotonic()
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
            t_end = time.monotonic()
            assert wait_until(lambda: any(sent > t_end for sent, _, _ in _calls(log)), 10)
        finally:
            polite.terminate()
            polite.wait(20)
            if hostile is not None:
                hostile.close()
    elapsed = t_end - t0
    calls = _calls(log)
    during = [(b - a) * 1e3 for a, b, _ in calls if t0 <= a <= t_end]
    assert silent == 0 and answered + len(refused) == 2000
    assert answered > 0 and all(r.kind == ErrorKind.OVERLOADED for r in refused)
    assert elapsed < 10.0  # within the queries' own timeout: none was left to time out
    inside = [(b - a) * 1e3 for a, b, _ in calls if t0 <= a and b <= t_end]
    assert all(ok for _, _, ok in calls)
    said = f"polite round trips during the burst (ms): {sorted(during)}; the burst took {elapsed * 1e3:.0f} ms"
    assert len(inside) >= 3, said
    assert statistics.median(during) < 0.25 * elapsed * 1e3, said


def _second_env(endpoint: str, world: str) -> list[str]:
    return [sys.executable, "-m", "sqkf", "env", "--mode", "client", "--connect", endpoint,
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
    """The refusal is per world: a second world's env beside the first serves (docs/architecture.md §5's worlds)."""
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
    says so (its status set to False) before the next round forms, so that round starts at once
    without it (in tens of milliseconds), instead of the others waiting for it to time out: the
    bound is half of the shortest wait it would otherwise cost (`--wait-timeout`, 2 s), so that a
    loaded machine cannot break it."""
    extra = [] if wire == "publish" else ["--step-messages", "rpc"]
    with local_system(3, rounds=2, max_steps=40, connect_session=False, quiet=True, robot_args=extra,
                      robot_extra={1: ["--rounds", "1"]}) as system:
        codes = system.wait_robots(300)
        steps = system.event_rows("StepEvent")
    assert codes == [0, 0, 0]
    last_of_first = max((r for r in steps if r["data"]["round"] == 0), key=lambda r: r["data"]["step"])
    second = sorted((r for r in steps if r["data"]["round"] == 1), key=lambda r: r["data"]["step"])
    assert second and all(1 not in r["data"]["members"] for r in second)
    assert second[0]["t"] - last_of_first["t"] < 1.0


def _rss_after_large_payloads(endpoint: str, key: str, pid: int) -> tuple[float, float]:
    """(RSS before, RSS after) of process ``pid`` while one client session sends 300 requests
    carrying 2 MiB each to ``key`` and waits for their replies."""
    before = _rss_mb(pid)
    blob = np.random.default_rng(18).bytes(2 << 20)
    session = _raw(endpoint)
    try:
        pending = [session.get(key, payload=blob, timeout=10) for _ in range(300)]
        replies = [list(h) for h in pending]
    finally:
        session.close()
    assert all(replies)  # each answered (with the refusal), none left to time out
    return before, _rss_mb(pid)


def _rss_mb(pid: int) -> float:
    with open(f"/proc/{pid}/status") as fh:
        return next(int(line.split()[1]) for line in fh if line.startswith("VmRSS")) / 1024


@pytest.mark.long
def test_large_payloads_cost_the_env_no_more_memory_than_they_cost_zenoh_itself(local_system, tmp_path):
    """300 requests of 2 MiB (twice our message limit) are refused before they are copied: the
    env's RSS grows by at most 5 MB more than a plain zenoh-python router's does for the same
    traffic (§6.3's env server, open to every client). Zenoh's own growth is the floor: it keeps
    about 20 MB per session that sent large messages, in a router with no code of ours."""
    port = free_port()
    router = subprocess.Popen([sys.executable, str(PROCS / "raw_router.py"),
                               f"tcp/127.0.0.1:{port}", "bench/raw"], stdout=subprocess.PIPE, text=True)
    try:
        assert router.stdout is not None and router.stdout.readline().startswith("READY")
        raw_before, raw_after = _rss_after_large_payloads(f"tcp/127.0.0.1:{port}", "bench/raw", router.pid)
    finally:
        router.terminate()
        router.wait(20)
    with local_system(3, start_robots=False, connect_session=False) as system:
        assert system.env_proc is not None
        env_before, env_after = _rss_after_large_payloads(system.endpoint, system.keys.env_rpc("get_goal"),
                                                          system.env_proc.pid)
    assert env_after - env_before <= (raw_after - raw_before) + 5.0


def test_a_request_over_the_message_limit_is_refused_with_its_size(local_system):
    """A 2 MiB request (our limit is 1 MiB) is answered `bad_request`, naming its size and the
    limit, without being copied or queued. Zenoh's own receive limit drops the first such
    message of a session unanswered (its caller times out), so the test sends two."""
    with local_system(3, start_robots=False, connect_session=False) as system:
        session = _raw(system.endpoint)
        try:
            blob = np.random.default_rng(18).bytes(2 << 20)
            key = system.keys.env_rpc("get_goal")
            first = list(session.get(key, payload=blob, timeout=2))
            second = list(session.get(key, payload=blob, timeout=10))
        finally:
            session.close()
    assert len(first) <= 1 and len(second) == 1 and second[0].err is not None
    refusal = decode(second[0].err.payload.to_bytes(), ErrorReply)
    assert refusal.kind == ErrorKind.BAD_REQUEST and "2097152 bytes, over the 1048576 byte limit" in refusal.message
