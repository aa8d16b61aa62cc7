"""Soak under attack (issue #18): 3 SQKF robots play, first undisturbed, then while a hostile
client on one session cycles through a burst of 2,000 queries, 2 MiB payloads at every
endpoint and random bytes at every endpoint. A well-behaved client calls ``get_goal`` every
50 ms throughout. Reports steps/s without and with the attack, the well-behaved client's
round trip p50/p99 during bursts and otherwise, the env's RSS over time, and lost rounds
(rounds in which the env saw a robot leave the team).

    python benchmarks/soak.py [--minutes 20] [--baseline-minutes 3] [--period 10]
"""

from __future__ import annotations

from sqkf.threads import single_thread_blas

single_thread_blas()

import argparse  # noqa: E402
import sys  # noqa: E402
import threading  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import machine, process_memory_mb  # noqa: E402

from protocol.codec import DecodeError, decode, encode  # noqa: E402
from protocol.interfaces import ENV_INTERFACE, ROBOT_INTERFACE  # noqa: E402
from protocol.keys import Keys  # noqa: E402
from protocol.models import EMPTY, ErrorReply  # noqa: E402
from transport.zenoh_session import make_config  # noqa: E402
from sqkf.harness import LocalSystem  # noqa: E402

N_ROBOTS = 3


def query_keys(keys: Keys) -> list[str]:
    """Every key a request can be sent to: the env's methods, shared and per robot, and each robot's."""
    out = [keys.env_rpc(m.name) for m in ENV_INTERFACE.methods]
    out += [keys.env_robot_rpc(m.name, i) for m in ENV_INTERFACE.methods if m.robot_scoped for i in range(N_ROBOTS)]
    out += [keys.robot_rpc(i, m.name) for m in ROBOT_INTERFACE.methods for i in range(N_ROBOTS)]
    return out


def publication_keys(keys: Keys) -> list[str]:
    """Every key a robot or the env listens on for publications."""
    return [keys.env_events, keys.vision_poses, keys.sim_truth,
            *(keys.step_report(i) for i in range(N_ROBOTS)), *(keys.action_list(i) for i in range(N_ROBOTS))]


def _ours(payload: bytes) -> bool:
    """An error reply from our server (an `ErrorReply`), not Zenoh's own timeout."""
    try:
        decode(payload, ErrorReply)
    except DecodeError:
        return False
    return True


class Hostile:
    """One session that attacks in a cycle; records when each burst ran."""

    def __init__(self, session, keys: Keys, period: float, seed: int) -> None:  # type: ignore[no-untyped-def]
        self.session, self.keys, self.period = session, keys, period
        self.rng = np.random.default_rng(seed)
        self.bursts: list[tuple[float, float]] = []  # (start, end) wall-clock of each 2,000-query burst
        self.sent = {"burst": 0, "large": 0, "garbage": 0}
        self.unanswered = 0  # no reply from the env: Zenoh's own timeout instead
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def start(self) -> None:
        self._thread.start()

    def _gets(self, keys: list[str], payloads: list[bytes], timeout: float) -> None:
        pending = [self.session.get(k, payload=p, timeout=timeout) for k, p in zip(keys, payloads)]
        for handler in pending:
            replies = list(handler)
            if not replies or (replies[0].err is not None and not _ours(replies[0].err.payload.to_bytes())):
                self.unanswered += 1

    def _run(self) -> None:
        queries, pubs = query_keys(self.keys), publication_keys(self.keys)
        kind = 0
        while not self._stop.wait(self.period):
            if kind == 0:  # a burst of 2,000 queries on one read-only env key
                key = self.keys.env_rpc(self.rng.choice(["get_obstacle_group", "get_round_state", "get_box_pose"]))
                t0 = time.time()
                self._gets([key] * 2000, [encode(EMPTY)] * 2000, 10)
                self.bursts.append((t0, time.time()))
                self.sent["burst"] += 2000
            elif kind == 1:  # 2 MiB at every endpoint
                blob = self.rng.bytes(2 << 20)
                self._gets(queries, [blob] * len(queries), 5)
                for key in pubs:
                    self.session.put(key, blob)
                self.sent["large"] += len(queries) + len(pubs)
            else:  # random bytes at every endpoint
                junk = [self.rng.bytes(int(self.rng.integers(1, 512))) for _ in queries]
                self._gets(queries, junk, 5)
                for key in pubs:
                    self.session.put(key, self.rng.bytes(int(self.rng.integers(1, 512))))
                self.sent["garbage"] += len(queries) + len(pubs)
            kind = (kind + 1) % 3

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(120)


class Polite:
    """A well-behaved client: ``get_goal`` every 50 ms, each round trip kept with its time."""

    def __init__(self, session, key: str) -> None:  # type: ignore[no-untyped-def]
        self.session, self.key = session, key
        self.calls: list[tuple[float, float | None]] = []  # (wall-clock, round trip ms or None when unanswered)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.wait(0.05):
            t0, w0 = time.perf_counter(), time.time()
            replies = list(self.session.get(self.key, payload=encode(EMPTY), timeout=5))
            ok = bool(replies) and replies[0].ok is not None
            self.calls.append((w0, (time.perf_counter() - t0) * 1e3 if ok else None))

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(10)


def rate(times: list[float]) -> float:
    return (len(times) - 1) / (times[-1] - times[0]) if len(times) > 1 else 0.0


def pct(values: list[float], q: float) -> float:
    return float(np.percentile(values, q)) if values else float("nan")


def main() -> None:
    import zenoh

    ap = argparse.ArgumentParser()
    ap.add_argument("--minutes", type=float, default=20.0, help="under attack")
    ap.add_argument("--baseline-minutes", type=float, default=3.0, help="undisturbed, first")
    ap.add_argument("--period", type=float, default=10.0, help="seconds between attacks")
    ap.add_argument("--seed", type=int, default=18)
    args = ap.parse_args()
    print(f"machine: {machine()}")
    with LocalSystem(N_ROBOTS, rounds=10**6, max_steps=500, connect_session=False, quiet=True) as system:
        assert system.env_proc is not None
        pid = system.env_proc.pid
        polite_session = zenoh.open(make_config("client", connect=[system.endpoint]))
        hostile_session = zenoh.open(make_config("client", connect=[system.endpoint]))
        polite = Polite(polite_session, system.keys.env_rpc("get_goal"))
        rss: list[tuple[float, float]] = []
        t_start = time.time()
        t_attack = t_start + 60 * args.baseline_minutes
        t_end = t_attack + 60 * args.minutes
        hostile = Hostile(hostile_session, system.keys, args.period, args.seed)
        attacking = False
        while time.time() < t_end:
            if time.time() >= t_attack and not attacking:
                hostile.start()
                attacking = True
            rss.append((time.time() - t_start, process_memory_mb(pid)["rss"]))
            now = time.time()
            time.sleep(max(0.0, min(10.0, t_end - now) if attacking else min(10.0, t_attack - now)))
        hostile.stop()
        polite.stop()
        hostile_session.close()
        polite_session.close()
        steps = [r["t"] for r in system.event_rows("StepEvent")]
        left = [r["t"] for r in system.event_rows("RobotStatus") if not r["data"]["alive"]]
        rounds = [r["t"] for r in system.event_rows("RoundEvent")]
        alive = [p.poll() is None for p in system.robot_procs]
    base = rate([t for t in steps if t_start + 30 < t < t_attack])
    under = rate([t for t in steps if t_attack < t < t_end])
    in_burst = [ms for t, ms in polite.calls if ms is not None and any(a <= t <= b + 0.2 for a, b in hostile.bursts)]
    outside = [ms for t, ms in polite.calls if ms is not None and t > t_attack
               and not any(a <= t <= b + 0.2 for a, b in hostile.bursts)]
    lost_calls = sum(1 for _, ms in polite.calls if ms is None)
    last15 = [m for t, m in rss if t >= (t_end - t_start) - 15 * 60]
    print(f"\n3 SQKF robots, {args.baseline_minutes:g} min undisturbed then {args.minutes:g} min under attack "
          f"(one hostile session, an attack every {args.period:g} s: {len(hostile.bursts)} bursts of 2,000 queries, "
          f"{hostile.sent['large']} messages of 2 MiB, {hostile.sent['garbage']} of random bytes)")
    print("| | value |")
    print("|---|---:|")
    print(f"| steps/s undisturbed | {base:,.0f} |")
    print(f"| steps/s under attack | {under:,.0f} ({100 * under / base:.0f} %) |" if base else "| steps/s | – |")
    print(f"| polite get_goal during bursts: p50 / p99 ms (n) | {pct(in_burst, 50):.1f} / {pct(in_burst, 99):.1f} "
          f"({len(in_burst)}) |")
    print(f"| polite get_goal otherwise under attack: p50 / p99 ms | {pct(outside, 50):.1f} / {pct(outside, 99):.1f} |")
    print(f"| polite calls unanswered | {lost_calls} of {len(polite.calls)} |")
    print(f"| hostile queries with no reply from the env (Zenoh's timeout) | {hostile.unanswered} |")
    print(f"| env RSS: start / at attack / end, MB | {rss[0][1]:.0f} / "
          f"{min(rss, key=lambda r: abs(r[0] - 60 * args.baseline_minutes))[1]:.0f} / {rss[-1][1]:.0f} |")
    if last15:
        print(f"| env RSS growth over the last 15 min | {100 * (last15[-1] - last15[0]) / last15[0]:+.1f} % |")
    print(f"| rounds played | {len(rounds)} |")
    print(f"| lost rounds (a robot left the team) | {len(left)} |")
    print(f"| robots still running at the end | {sum(alive)} of {len(alive)} |")
    print("env RSS over time (min, MB): " + ", ".join(f"{t / 60:.0f}: {m:.0f}" for t, m in rss[::6]))


if __name__ == "__main__":
    main()
