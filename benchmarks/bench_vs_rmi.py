"""Distributed steps/s beside the thesis's own system in Java RMI (issues #17, #28), measured
alternately on this machine in one run: the RMI anchor (its ``run.sh``, one JVM per process,
given by ``--rmi`` or ``SQKF_RMI_ANCHOR``), then ours (one Python process per robot and the env),
for each team size, ``--pairs`` times; then medians and ratios. Ours runs SQKF's sequential
protocol up to six robots and independent Q beyond, as the anchor does; with the robots linked
through the env only (``client``), linked directly as well (``peer``), and on the thesis's calls
(``rpc``). Beside each: the CPU per step of every process and their threads, from /proc (the
anchor samples its JVMs' CPU the same way), and the floor: the one-way hops of a step's critical
path times their measured latency, a bare zenoh-python ring sending exactly a step's messages
with no application code, the same ring with our wire contract (each message packed and validated
on arrival, nothing else), and our agents as threads of one process with no transport.

    python benchmarks/bench_vs_rmi.py --rmi PATH [--robots 3,6,10,20] [--pairs 2]
"""

from __future__ import annotations

from sqkf.threads import single_thread_blas

single_thread_blas()  # before numpy loads

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import os  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import TypeVar  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from distributed import Run, run_distributed  # noqa: E402
from floor import Ring, agents_without_transport, one_way_latencies, ring_steps_per_second, step_floor_us  # noqa: E402
from machine import machine  # noqa: E402
from rmi_anchor import anchor_folder, rmi_run  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
# the floor's rings: the bare message pattern, then the same with our wire contract (issue #28's
# floor: every message our model, validated on arrival), worked in the callback or on a thread of its own
RINGS: dict[str, tuple[str, dict[str, bool]]] = {
    "client": ("client", {}), "peer": ("peer", {}), "hand-off": ("client", {"hand_off": True}),
    "contract": ("client", {"contract": True}), "contract, hand-off": ("client", {"contract": True, "hand_off": True}),
    "work": ("client", {"contract": True, "work": True})}  # and the step's own work (independent learners: n > 6)
OURS = {"client": [], "peer": ["--mode", "peer", "--listen", "tcp/127.0.0.1:0"], "rpc": ["--step-messages", "rpc"]}


def ours(n: int, variant: str, rounds: int, steps: int) -> Run:
    learner = "sqkf" if n <= 6 else "independent"
    return run_distributed(n, learner, rounds, steps, warmup=50, robot_args=OURS[variant])


R = TypeVar("R", Run, Ring)


def _median_run(runs: list[R]) -> R:
    """The run of median rate (its CPU and threads belong to it), with the median of the runs'
    rates as its rate: of an even number, the mean of the middle two, as the anchor's is taken
    (the lower of the two, as it was, set ours against the anchor's mean)."""
    run = sorted(runs, key=lambda r: r.rate)[(len(runs) - 1) // 2]
    rate = statistics.median(r.rate for r in runs)
    return dataclasses.replace(run, rate=rate) if isinstance(run, Run) else run._replace(rate=rate)


def _goal(n: int, rmi: float) -> float:
    """Issue #28's goal: 1.5× the anchor up to six robots (the sequential protocol), 2.5× beyond."""
    return rmi * (1.5 if n <= 6 else 2.5)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--robots", default="3,6,10,20")
    ap.add_argument("--pairs", type=int, default=2, help="alternations of RMI and ours per team size")
    ap.add_argument("--meas", type=int, default=10, help="the anchor's timed window, s")
    ap.add_argument("--rounds", type=int, default=3, help="our rounds per run (500 steps each)")
    ap.add_argument("--rmi", default=None, help="the anchor's folder (its run.sh); default $SQKF_RMI_ANCHOR")
    ap.add_argument("--variants", default="client,peer,rpc")
    args = ap.parse_args()
    anchor = anchor_folder(args.rmi)
    sizes = [int(x) for x in args.robots.split(",")]
    variants = args.variants.split(",")
    print(f"machine: {machine()}")
    hops = one_way_latencies(str(ROOT))
    print(f"one-way latency (raw zenoh-python): client → router {hops['router']:.0f} µs, "
          f"client → router → client {hops['peer']:.0f} µs")
    rows = []
    by_pair: dict[int, list[float]] = {}  # ours (the first variant) ÷ the anchor, within each alternation
    with tempfile.TemporaryDirectory(prefix="rmi-step-") as work:
        for n in sizes:
            rmi: list[dict[str, float]] = []
            mine: dict[str, list[Run]] = {v: [] for v in variants}
            rings: dict[str, list[Ring]] = {k: [] for k in RINGS}
            for pair in range(args.pairs):
                rmi.append(rmi_run(anchor, n, Path(work), pair + 1, args.meas))
                for v in variants:
                    mine[v].append(ours(n, v, args.rounds, 500))
                for k, (mode, kwargs) in RINGS.items():
                    if not kwargs.get("work") or n > 6:
                        rings[k].append(ring_steps_per_second(n, mode, str(ROOT), **kwargs))
                print(f"  {n} robots, pair {pair + 1}: RMI {rmi[-1]['steps_per_s']:.0f} "
                      f"({rmi[-1]['cpu_us_per_step']:.0f} µs CPU); "
                      + "; ".join(f"{v} {mine[v][-1].rate:.0f} ({mine[v][-1].columns})" for v in variants)
                      + "; rings " + ", ".join(f"{k} {x[-1].rate:.0f}" for k, x in rings.items() if x), flush=True)
            by_pair[n] = [m.rate / r["steps_per_s"] for m, r in zip(mine[variants[0]], rmi)]
            ring = {k: _median_run(x) for k, x in rings.items() if x}
            alone = {k: agents_without_transport(n, kernels=k) for k in ("compiled", "plain")}
            rows.append((n, statistics.median(r["steps_per_s"] for r in rmi),
                         statistics.median(r["cpu_us_per_step"] for r in rmi),
                         {v: _median_run(x) for v, x in mine.items()}, ring, step_floor_us(n, hops), alone))
    print()
    head = " | ".join(f"ours {v} | ÷ RMI" for v in variants)
    print(f"| robots | Java RMI steps/s | {head} | bare ring client / peer / client with hand-off | "
          "floor µs (steps/s) | our agents, no transport, compiled / plain: steps/s |")
    print("|---:|---:|" + "---:|---:|" * len(variants) + "---:|---:|---:|")
    for n, r, _, m, ring, floor, alone in rows:
        cells = " | ".join(f"{m[v].rate:,.0f} | {m[v].rate / r:.2f}" for v in variants)
        print(f"| {n} | {r:,.0f} | {cells} | {ring['client'].rate:,.0f} / {ring['peer'].rate:,.0f} / "
              f"{ring['hand-off'].rate:,.0f} | "
              f"{floor:.0f} ({1e6 / floor:,.0f}) | {alone['compiled'][0]:,.0f} / {alone['plain'][0]:,.0f} |")
    print(f"\nOurs ({variants[0]}) ÷ RMI within each alternation, the two measured minutes apart (the machine's "
          "speed drifts over a run, and each side's median may come from another alternation):")
    for n, ratios in by_pair.items():
        print(f"  {n} robots: {', '.join(f'{x:.2f}' for x in ratios)}; median {statistics.median(ratios):.2f}")
    print("\nCPU per team step, µs, from /proc over the same window as the rate (ours: the default wire, client)")
    print("| robots | Java RMI, all JVMs | ours: env | a robot (median) | all processes | "
          "threads: env / most in a robot | no transport, compiled / plain | bare ring, all its processes |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|")
    for n, _, rcpu, m, ring, _, alone in rows:
        c = m[variants[0]]
        print(f"| {n} | {rcpu:,.0f} | {c.env_cpu_us:,.0f} | {c.robot_cpu_us:,.0f} | {c.total_cpu_us:,.0f} | "
              f"{c.env_threads} / {c.robot_threads} | {alone['compiled'][1]:,.0f} / {alone['plain'][1]:,.0f} | "
              f"{ring['client'].cpu_us:,.0f} |")
    print(f"(medians of {args.pairs} alternations; RMI window {args.meas} s after its warm-up; ours "
          f"{args.rounds} × 500 steps after 50)")
    print("\nThe floor under the goals: the ring with our wire contract and nothing else (no learning, no world), "
          "beside the goal's rate")
    print("| robots | Java RMI steps/s | goal: ours ≥ | contract ring, in the callback | ÷ RMI | with a hand-off | "
          "÷ RMI | its CPU µs per step (callback / hand-off) | Java RMI's CPU µs |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for n, r, rcpu, _, ring, _, _ in rows:
        goal = _goal(n, r)
        bare, handed = ring["contract"], ring["contract, hand-off"]
        print(f"| {n} | {r:,.0f} | {goal:,.0f} | {bare.rate:,.0f} | {bare.rate / r:.2f} | {handed.rate:,.0f} | "
              f"{handed.rate / r:.2f} | {bare.cpu_us:,.0f} / {handed.cpu_us:,.0f} | {rcpu:,.0f} |")
    cores = os.cpu_count() or 1
    print(f"\nThe CPU ceiling: the contract ring's CPU per step (with its hand-off, as our processes work) plus our "
          f"agents' own CPU per step with no transport (plain, as a robot runs), spread over all {cores} cores with "
          "none idle; an estimate (both count some thread wake-ups), not a bound")
    print("| robots | Java RMI steps/s | goal: ours ≥ | contract + our own work, CPU µs per step | ceiling steps/s "
          "| ÷ RMI | ours, client | of the ceiling |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|")
    for n, r, _, m, ring, _, alone in rows:
        goal = _goal(n, r)
        cpu = ring["contract, hand-off"].cpu_us + alone["plain"][1]
        ceiling = cores * 1e6 / cpu
        got = m[variants[0]].rate
        print(f"| {n} | {r:,.0f} | {goal:,.0f} | {cpu:,.0f} | {ceiling:,.0f} | {ceiling / r:.2f} | {got:,.0f} | "
              f"{got / ceiling:.0%} |")
    _work_floor(rows, variants[0])


def _work_floor(rows: list, variant: str) -> None:  # type: ignore[type-arg]
    """Beyond six robots: the ring that also does the step's own work (each robot perceives,
    learns and chooses on the plain kernels; the hub steps the world and logs the event), with
    none of our processes' machinery around it: the floor of our processes' work, run cold in
    separate processes, beside ours."""
    work = [(n, r, m[variant], ring["work"]) for n, r, _, m, ring, _, _ in rows if "work" in ring]
    if not work:
        return
    print("\nThe floor of our own work: the contract ring that also perceives, learns and chooses in each robot and "
          "steps and logs the world in the hub, with no executor, barrier bookkeeping or membership around it")
    print("| robots | Java RMI steps/s | goal: ours ≥ | work ring steps/s | ÷ RMI | its CPU µs per step: all / a robot "
          "| ours, client | of the work ring | ours: all / a robot |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for n, r, mine, ring in work:
        print(f"| {n} | {r:,.0f} | {_goal(n, r):,.0f} | {ring.rate:,.0f} | {ring.rate / r:.2f} | "
              f"{ring.cpu_us:,.0f} / {ring.robot_cpu_us:,.0f} | {mine.rate:,.0f} | {mine.rate / ring.rate:.0%} | "
              f"{mine.total_cpu_us:,.0f} / {mine.robot_cpu_us:,.0f} |")


if __name__ == "__main__":
    main()
