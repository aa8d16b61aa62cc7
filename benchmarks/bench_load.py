"""Load (issue #9 item 6; §2.8 puts the thesis's upper bound at 20 robots): one world of
20 robots, and 10 worlds of 3 robots at once, every env and robot its own process on
this machine. Reports steps/s, the env's RPC round trip as a robot sees it under that
load (a probe calls ``get_round_state`` on every env 20 times a second), and lost
rounds (rounds that did not end, robots that did not exit cleanly). The baseline, one
world of 3 robots, runs in the same session; each case runs ``--repeats`` times and the
figures are medians.

    python benchmarks/bench_load.py [--repeats 3] [--steps 400]
"""

from __future__ import annotations

from sqkf.threads import single_thread_blas

single_thread_blas()

import argparse  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import threading  # noqa: E402
import time  # noqa: E402
from contextlib import ExitStack  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import machine  # noqa: E402

from sqkf.harness import LocalSystem  # noqa: E402
from transport.rpc import RemoteError  # noqa: E402


@dataclass
class Run:
    per_world: list[float]  # steady steps/s of each world while every world ran
    total: float  # steps/s of all worlds together in that window
    rtt_us: list[float]  # probe round trips
    lost_rounds: int
    failed_robots: int


def _probe(systems: list[LocalSystem], stop: threading.Event, out: list[float]) -> None:
    clients = [s.env_client(timeout=2.0) for s in systems]
    while not stop.is_set():
        for c in clients:
            t0 = time.perf_counter()
            try:
                c.get_round_state()
            except RemoteError:
                continue
            out.append((time.perf_counter() - t0) * 1e6)
        stop.wait(0.05)


def run(worlds: int, robots: int, rounds: int, steps: int, seed: int) -> Run:
    with ExitStack() as stack:
        systems = [stack.enter_context(LocalSystem(robots, learner="independent", rounds=rounds, seed=seed + w,
                                                   max_steps=steps, world=f"load{seed}x{w}", start_robots=False,
                                                   startup_timeout=300, quiet=True))
                   for w in range(worlds)]
        for s in systems:  # all worlds start together
            s.start_robot_processes()
        stop, rtt = threading.Event(), []
        prober = threading.Thread(target=_probe, args=(systems, stop, rtt), daemon=True)
        prober.start()
        codes = [c for s in systems for c in s.wait_robots(3600)]
        stop.set()
        prober.join(10)
        times = [[r["t"] for r in s.event_rows("StepEvent")] for s in systems]
        ended = [len(s.events("RoundEvent")) for s in systems]
    start = max(t[min(20, len(t) - 1)] for t in times)  # every world past its first 20 steps
    end = min(t[-1] for t in times)  # until the first world finished
    counts = [sum(start <= x <= end for x in t) for t in times]
    span = max(end - start, 1e-9)
    return Run(per_world=[c / span for c in counts], total=sum(counts) / span, rtt_us=rtt,
               lost_rounds=sum(rounds - e for e in ended), failed_robots=sum(c != 0 for c in codes))


def _pct(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))] if ordered else float("nan")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--steps", type=int, default=400, help="step cap of a round")
    args = ap.parse_args()
    print(f"machine: {machine()}")
    cases = {"baseline: 1 world x 3 robots": (1, 3), "1 world x 20 robots": (1, 20), "10 worlds x 3 robots": (10, 3)}
    results: dict[str, list[Run]] = {name: [] for name in cases}
    for rep in range(args.repeats):  # cases interleaved, so drift in the machine's load hits each
        for name, (worlds, robots) in cases.items():
            results[name].append(run(worlds, robots, args.rounds, args.steps, seed=100 * rep))
    base = statistics.median(r.total for r in results["baseline: 1 world x 3 robots"])
    print(f"independent Q, {args.rounds} rounds of {args.steps} steps per world, {args.repeats} runs per case")
    print(f"{'case':<30} {'steps/s (all worlds)':>20} {'per world':>10} {'vs base':>8} {'rtt p50':>9} "
          f"{'rtt p99':>9} {'lost rounds':>11} {'failed robots':>13}")
    for name, runs in results.items():
        total = statistics.median(r.total for r in runs)
        world = statistics.median(statistics.median(r.per_world) for r in runs)
        p50 = statistics.median(_pct(r.rtt_us, 0.5) for r in runs)
        p99 = statistics.median(_pct(r.rtt_us, 0.99) for r in runs)
        print(f"{name:<30} {total:>20.0f} {world:>10.0f} {total / base - 1:>+8.0%} {p50:>7.0f}µs {p99:>7.0f}µs "
              f"{sum(r.lost_rounds for r in runs):>11} {sum(r.failed_robots for r in runs):>13}")
        print(f"{'':<30} runs: {', '.join(f'{r.total:.0f}' for r in runs)} steps/s")


if __name__ == "__main__":
    main()
