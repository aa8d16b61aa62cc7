"""Trainer throughput (env steps/s, 3 robots, one process) for each learner, beside the
step-by-step agent path running the same functions (the baseline, same run), and peak
memory of the 5-robot team-Q and SQKF studies (issue #2, Performance).

    python benchmarks/bench_trainer.py [--rounds 200]
"""

from __future__ import annotations

from sqkf.threads import single_thread_blas

single_thread_blas()  # before numpy loads

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import machine  # noqa: E402

from world.config import WorldConfig  # noqa: E402
from world.kinematic import World  # noqa: E402
from learning.learners import make_team  # noqa: E402
from learning.training.stepwise import run_round_stepwise  # noqa: E402
from learning.training.trainer import Trainer  # noqa: E402
from learning.training.variants import learner_config  # noqa: E402

MEMORY_PROBE = """
import json, resource, sys
from world.config import WorldConfig
from learning.training.trainer import Trainer
from learning.training.variants import learner_config
kind, rounds = sys.argv[1], int(sys.argv[2])
t = Trainer(WorldConfig(n_robots=5), learner_config(kind, 5), seed=0)
steps = sum(t.run_round().steps for _ in range(rounds))
print(json.dumps({"steps": steps, "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def compiled_rate(variant: str, rounds: int, repeats: int) -> float:
    rates = []
    for rep in range(repeats):
        t = Trainer(WorldConfig(), learner_config(variant, 3), seed=rep)
        t.run_round()
        t0 = time.perf_counter()
        steps = sum(t.run_round().steps for _ in range(rounds))
        rates.append(steps / (time.perf_counter() - t0))
    return statistics.median(rates)


def stepwise_rate(variant: str, seconds: float) -> float:
    world = World(WorldConfig(), seed=0)
    team = make_team(learner_config(variant, 3), seed=0)
    run_round_stepwise(World(WorldConfig(max_steps=50), seed=1), make_team(learner_config(variant, 3), seed=1))
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        steps += len(run_round_stepwise(world, team)[1])
    return steps / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--memory-rounds", type=int, default=50)
    args = ap.parse_args()
    print(f"machine: {machine()}")
    print(f"{'learner':<12} {'compiled steps/s':>17} {'step-by-step steps/s':>21} {'speed-up':>9}")
    for variant in ("independent", "team", "sqkf", "sequential"):
        fast = compiled_rate(variant, args.rounds, args.repeats)
        slow = stepwise_rate(variant, 5.0)
        print(f"{variant:<12} {fast:>17,.0f} {slow:>21,.0f} {fast / slow:>8.0f}×")
    for kind in ("team", "sqkf"):
        out = subprocess.run([sys.executable, "-c", MEMORY_PROBE, kind, str(args.memory_rounds)], check=True,
                             capture_output=True, text=True)
        probe = json.loads(out.stdout)
        print(f"5 robots, {kind}: peak RSS {probe['rss_mb']:.0f} MiB after {args.memory_rounds} rounds "
              f"({probe['steps']:,} steps); dense float64 tables for 5 separate team-Q robots would be "
              f"{5 * 8192 * 6**5 * 8 / 2**30:.2f} GiB")


if __name__ == "__main__":
    main()
