"""Distributed steps/s beside the thesis's own system in Java RMI (issue #17), measured
alternately on this machine in one run: the RMI anchor (`../shared/anchors/rmi-step/run.sh`,
one JVM per process), then ours (one Python process per robot and the env), for each team
size, ``--pairs`` times; then medians and ratios. Ours runs SQKF's sequential protocol up to six
robots and independent Q beyond, as the anchor does; with the robots linked through the env
only (``client``), linked directly as well (``peer``), and on the thesis's calls (``rpc``).
The floor beside it: the one-way hops of a step's critical path times their measured latency,
and a bare zenoh-python ring sending exactly a step's messages with no application code.

    python benchmarks/bench_vs_rmi.py [--robots 3,6,10,20] [--pairs 2] [--rmi PATH]
"""

from __future__ import annotations

from sqkf.threads import single_thread_blas

single_thread_blas()  # before numpy loads

import argparse  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from distributed import steps_per_second  # noqa: E402
from floor import agents_without_transport, one_way_latencies, ring_steps_per_second, step_floor_us  # noqa: E402
from machine import machine  # noqa: E402
from rmi_anchor import RMI, rmi_run  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
OURS = {"client": [], "peer": ["--mode", "peer", "--listen", "tcp/127.0.0.1:0"], "rpc": ["--step-messages", "rpc"]}


def ours(n: int, variant: str, rounds: int, steps: int) -> float:
    learner = "sqkf" if n <= 6 else "independent"
    rate, _ = steps_per_second(n, learner, rounds, steps, warmup=50, robot_args=OURS[variant])
    return rate


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--robots", default="3,6,10,20")
    ap.add_argument("--pairs", type=int, default=2, help="alternations of RMI and ours per team size")
    ap.add_argument("--meas", type=int, default=10, help="the anchor's timed window, s")
    ap.add_argument("--rounds", type=int, default=3, help="our rounds per run (500 steps each)")
    ap.add_argument("--rmi", default=str(RMI), help="the anchor's folder")
    ap.add_argument("--variants", default="client,peer,rpc")
    args = ap.parse_args()
    sizes = [int(x) for x in args.robots.split(",")]
    variants = args.variants.split(",")
    print(f"machine: {machine()}")
    hops = one_way_latencies(str(ROOT))
    print(f"one-way latency (raw zenoh-python): client → router {hops['router']:.0f} µs, "
          f"client → router → client {hops['peer']:.0f} µs")
    rows = []
    with tempfile.TemporaryDirectory(prefix="rmi-step-") as work:
        for n in sizes:
            rmi: list[float] = []
            mine: dict[str, list[float]] = {v: [] for v in variants}
            for pair in range(args.pairs):
                rmi.append(rmi_run(Path(args.rmi), n, Path(work), pair + 1, args.meas)["steps_per_s"])
                for v in variants:
                    mine[v].append(ours(n, v, args.rounds, 500))
                print(f"  {n} robots, pair {pair + 1}: RMI {rmi[-1]:.0f}; "
                      + ", ".join(f"{v} {mine[v][-1]:.0f}" for v in variants), flush=True)
            ring = {m: ring_steps_per_second(n, m, str(ROOT)) for m in ("client", "peer")}
            ring["hand-off"] = ring_steps_per_second(n, "client", str(ROOT), hand_off=True)
            alone = agents_without_transport(n)
            rows.append((n, statistics.median(rmi), {v: statistics.median(x) for v, x in mine.items()}, ring,
                         step_floor_us(n, hops), alone))
    print()
    head = " | ".join(f"ours {v} | ÷ RMI" for v in variants)
    print(f"| robots | Java RMI steps/s | {head} | bare ring client / peer / client with hand-off | "
          "floor µs (steps/s) | our agents, no transport: steps/s, CPU µs/step |")
    print("|---:|---:|" + "---:|---:|" * len(variants) + "---:|---:|---:|")
    for n, r, m, ring, floor, alone in rows:
        cells = " | ".join(f"{m[v]:,.0f} | {m[v] / r:.2f}" for v in variants)
        print(f"| {n} | {r:,.0f} | {cells} | {ring['client']:,.0f} / {ring['peer']:,.0f} / {ring['hand-off']:,.0f} | "
              f"{floor:.0f} ({1e6 / floor:,.0f}) | {alone[0]:,.0f}, {alone[1]:,.0f} |")
    print(f"(medians of {args.pairs} alternations; RMI window {args.meas} s after its warm-up; ours "
          f"{args.rounds} × 500 steps after 50)")


if __name__ == "__main__":
    main()
