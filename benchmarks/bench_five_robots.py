"""Five-robot SQKF's memory through a training run (issue #32 item 4): the peak RSS of a
process that trains a 5-robot team, with the entry filter's blocks and the Q tables held
as float64 and as float32, each in a process of its own, beside the same process that only
imports the trainer (the baseline, measured in the same run).

    python benchmarks/bench_five_robots.py [--rounds 10000] [--seed 0] [--dtypes float64,float32]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import machine  # noqa: E402

_CHILD = """
import json, sys, time
from sqkf.threads import single_thread_blas
single_thread_blas()
sys.path.insert(0, {bench!r})
from machine import peak_rss_mb
from world.config import WorldConfig
from learning.training.experiment import run_training
from learning.training.trainer import make_trainer
from learning.training.variants import learner_config
from learning.learners.entry_filter_arrays import ES_FIELDS
rounds, seed, dtype = {rounds}, {seed}, {dtype!r}
if rounds == 0:
    print(json.dumps({{"rss": peak_rss_mb()}}))
    raise SystemExit
cfg = learner_config("sqkf", 5, kalman_dtype=dtype, table_dtype=dtype)
trainer = make_trainer(WorldConfig(n_robots=5), cfg, seed=seed)
t0 = time.perf_counter()
done = run_training(trainer, rounds)
print(json.dumps({{"rss": peak_rss_mb(), "seconds": time.perf_counter() - t0, "steps": sum(r.steps for r in done),
                  "reached": sum(r.reached for r in done[-500:]) / min(500, len(done)),
                  "filter_mb": sum(int(f.sc[ES_FIELDS.index("used")]) * f.pool.itemsize
                                   for f in trainer.team.efs) / 2 ** 20}}))
"""


def measure(rounds: int, seed: int, dtype: str) -> dict[str, float]:
    code = _CHILD.format(bench=str(Path(__file__).resolve().parent), rounds=rounds, seed=seed, dtype=dtype)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=10_000, help="training rounds (the thesis's full run: 10,000)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--dtypes", default="float64,float32", help="what the blocks and tables are held as, in turn")
    args = ap.parse_args()
    print(machine())
    base = measure(0, args.seed, "float64")
    print(f"baseline (imports only): {base['rss']:.0f} MiB peak RSS")
    for dtype in args.dtypes.split(","):
        got = measure(args.rounds, args.seed, dtype)
        print(f"5 robots, {args.rounds:,} rounds, blocks and tables {dtype}: {got['rss']:.0f} MiB peak RSS "
              f"({got['filter_mb']:.0f} MiB in the filters' pools), {got['steps']:,} steps in {got['seconds']:.0f} s, "
              f"last 500 rounds {got['reached']:.1%} reached")


if __name__ == "__main__":
    main()
