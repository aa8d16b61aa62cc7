"""Chaos on a LAN (issue #31): the env on host 1 and 3 SQKF robots on hosts 2-4 of a LAN of
network namespaces (`sqkf.netlab`, needs root) play at full speed; first undisturbed, then
while every 20-40 s a random member's link (the env's or a robot's) drops for 1-30 s. Reports
rounds played, re-formed (the team changed within the round) and lost (begun, never ended),
robots alive at the end, the time from a link's return to the member's next step (median and
p95), and the steps/s between drops against the undisturbed run, with the machine. The hosts are
set up as deploy/sysctl/90-sqkf-lan.conf sets a LAN's machines (TCP's back-off capped at 1 s);
``--rto-max-ms 0`` leaves the kernel's default, for the comparison.

    python benchmarks/chaos.py [--minutes 10] [--baseline-minutes 2] [--seed 1] [--rto-max-ms 1000]
"""

from __future__ import annotations

from sqkf.threads import single_thread_blas

single_thread_blas()

import argparse  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import machine  # noqa: E402

from sqkf.harness import LocalSystem  # noqa: E402
from sqkf.netlab import TCP_RTO_MAX_MS, NetLab  # noqa: E402

ENV_HOST = 1
N_ROBOTS = 3


@dataclass(frozen=True)
class Drop:
    member: str  # "env" or "robot <id>"
    cut: float  # wall clock
    back: float


def _host(member: str) -> int:
    return ENV_HOST if member == "env" else 2 + int(member.split()[1])


def _steps_per_second(rows: list[dict], start: float, end: float) -> float:
    n = sum(1 for r in rows if r["schema"] == "StepEvent" and start <= r["t"] < end)
    return n / (end - start) if end > start else 0.0


def _rejoin_times(rows: list[dict], drops: list[Drop]) -> list[float | None]:
    """From each link's return to the member's next step (for the env: the team's next step); None:
    it never stepped again."""
    steps = [r for r in rows if r["schema"] == "StepEvent"]
    out: list[float | None] = []
    for d in drops:
        robot = None if d.member == "env" else int(d.member.split()[1])
        nxt = next((r["t"] for r in steps if r["t"] > d.back and (robot is None or r["data"]["actions"][robot] >= 0)),
                   None)
        out.append(None if nxt is None else nxt - d.back)
    return out


def _let_go(rows: list[dict], d: Drop) -> bool:
    """Did the env let the member go (its lease ran out) during the drop? (The env: any robot.)"""
    return any(r["schema"] == "RobotStatus" and not r["data"]["alive"] and d.cut <= r["t"] <= d.back + 1.0
               and (d.member == "env" or r["data"]["robot_id"] == int(d.member.split()[1])) for r in rows)


def _rounds(rows: list[dict]) -> tuple[int, int, int]:
    """Rounds played (ended), re-formed (their steps' teams differ), lost (begun, never ended; the
    round in play when the run stopped is neither)."""
    teams: dict[tuple[str, int], set[tuple[int, ...]]] = {}
    ended = set()
    runs: list[str] = []
    for r in rows:
        run = r.get("run", "")
        if run not in runs:
            runs.append(run)
        if r["schema"] == "StepEvent":
            who = tuple(i for i, a in enumerate(r["data"]["actions"]) if a >= 0)
            teams.setdefault((run, r["data"]["round"]), set()).add(who)
        elif r["schema"] == "RoundEvent":
            ended.add((run, r["data"]["round"]))
    last = max(teams, key=lambda k: (runs.index(k[0]), k[1])) if teams else None
    lost = sum(1 for k in teams if k not in ended and k != last)
    return len(ended), sum(1 for k in ended if len(teams.get(k, ())) > 1), lost


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--minutes", type=float, default=10.0, help="how long the chaos lasts")
    ap.add_argument("--baseline-minutes", type=float, default=2.0, help="the undisturbed run before it")
    ap.add_argument("--seed", type=int, default=1, help="seeds the drops (who, when, how long) and the team")
    ap.add_argument("--max-steps", type=int, default=300, help="the rounds' step cap")
    ap.add_argument("--rto-max-ms", type=int, default=TCP_RTO_MAX_MS,
                    help="the hosts' cap on TCP's retransmission back-off (0: the kernel's default, 120 s)")
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    print(f"machine: {machine()}", flush=True)
    drops: list[Drop] = []
    with NetLab(N_ROBOTS + 1, tag="c", rto_max_ms=args.rto_max_ms or None) as lab:
        print(f"hosts' TCP back-off: {f'capped at {args.rto_max_ms} ms' if lab.rto_capped else 'the kernel default'}",
              flush=True)
        def place(who: str) -> tuple[str, ...]:
            return tuple(lab.on(ENV_HOST if who in ("env", "observer") else 2 + int(who.split()[1])))

        with LocalSystem(N_ROBOTS, learner="sqkf", rounds=10**9, seed=args.seed, max_steps=args.max_steps,
                         connect_session=False, listen=f"tcp/{lab.address(ENV_HOST)}:7447", place=place,
                         quiet=True, log_level="WARNING") as system:
            started = time.time()
            time.sleep(args.baseline_minutes * 60)  # the undisturbed run: what is measured is the team meanwhile
            chaos_from = time.time()
            members = ["env", *(f"robot {i}" for i in range(N_ROBOTS))]
            while time.time() - chaos_from < args.minutes * 60:
                time.sleep(float(rng.uniform(20, 40)))
                member, outage = members[int(rng.integers(len(members)))], float(rng.uniform(1, 30))
                cut = time.time()
                lab.cut(_host(member))
                time.sleep(outage)
                lab.restore(_host(member))
                drops.append(Drop(member, cut, time.time()))
                print(f"  {member}: link down {outage:4.1f} s", flush=True)
            time.sleep(10)  # the last drop's member rejoins

            alive = sum(1 for p in system.robot_procs if p.poll() is None)
            rows = system.event_rows()
    played, reformed, lost = _rounds([r for r in rows if r["t"] >= chaos_from])
    per_drop = _rejoin_times(rows, drops)
    rejoins = [t for t in per_drop if t is not None]
    between = [(d.back + 5.0, nxt.cut) for d, nxt in zip(drops, drops[1:]) if nxt.cut > d.back + 5.0]
    quiet = sum(_steps_per_second(rows, a, b) * (b - a) for a, b in between) / max(sum(b - a for a, b in between), 1e-9)
    base = _steps_per_second(rows, started + 5.0, chaos_from)
    p95 = float(np.percentile(rejoins, 95)) if rejoins else float("nan")
    print("\n| member | link down | let go | rejoined after |\n|---|---:|---|---:|")
    for d, t in zip(drops, per_drop):
        print(f"| {d.member} | {d.back - d.cut:.1f} s | {'yes' if _let_go(rows, d) else 'no'} | "
              f"{'never' if t is None else f'{t:.2f} s'} |")
    print(f"\n{args.minutes:g} min of chaos, {len(drops)} drops "
          f"({sum(d.member == 'env' for d in drops)} of the env's link), seed {args.seed}")
    print("| measure | value |\n|---|---|")
    print(f"| rounds played / re-formed / lost | {played} / {reformed} / {lost} |")
    print(f"| robots alive at the end | {alive} of {N_ROBOTS} |")
    print(f"| rejoin after a link returns, median / p95 | {statistics.median(rejoins) if rejoins else float('nan'):.2f}"
          f" s / {p95:.2f} s ({len(rejoins)} of {len(drops)} drops) |")
    print(f"| steps/s between drops / undisturbed ({args.baseline_minutes:g} min before) | {quiet:.0f} / {base:.0f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
