"""Kalman reward filter at |S| = 8192 on a ≥ 1 M-step stream recorded from real SQKF
training, beside the dense textbook filter measured at small sizes and extrapolated, and
the dense rank-1 form measured at full size (issue #2, Performance).

    python benchmarks/bench_kalman.py [--steps 1000000]
"""

from __future__ import annotations

from sqkf.threads import single_thread_blas

single_thread_blas()  # before numpy loads

import argparse
import statistics
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import machine, peak_rss_mb  # noqa: E402

from world.config import WorldConfig  # noqa: E402
from learning.learners import LearnerConfig  # noqa: E402
from learning.learners.kalman import RewardFilter  # noqa: E402
from learning.training.trainer import Trainer  # noqa: E402


def record_stream(steps: int, seed: int) -> tuple[np.ndarray, np.ndarray, int]:
    """(states, global rewards) seen by robot 1 while an SQKF team trains."""
    trainer = Trainer(WorldConfig(), LearnerConfig(kind="sqkf"), seed=seed)
    states, rewards, rounds = [], [], 0
    total = 0
    while total < steps:
        r = trainer.run_round(record=True)
        states.append(r.trace.states)
        rewards.append(r.trace.rewards)
        total += r.steps
        rounds += 1
    return np.concatenate(states)[:steps], np.concatenate(rewards)[:steps], rounds


def dense_filterpy_step_seconds(n_states: int, steps: int = 5) -> float:
    from filterpy.kalman import KalmanFilter

    n = n_states + 1
    kf = KalmanFilter(dim_x=n, dim_z=1, dim_u=n)
    kf.x = np.zeros((n, 1)); kf.P = np.eye(n); kf.F = np.eye(n); kf.R = np.zeros((1, 1))
    kf.B = np.zeros((n, n)); kf.B[-1, -1] = 1.0
    kf.Q = np.zeros((n, n)); kf.Q[-1, -1] = 0.1
    u = np.zeros((n, 1))
    rng = np.random.default_rng(0)
    times = []
    for _ in range(steps):
        H = np.zeros((1, n)); H[0, int(rng.integers(n_states))] = 1.0; H[0, -1] = 1.0
        t0 = time.perf_counter()
        kf.predict(u=u)
        kf.update(np.array([[float(rng.normal())]]), H=H)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def dense_rank1_step_seconds(n_states: int, steps: int = 5) -> float:
    """The textbook filter in its cheapest dense form (rank-1 update of the full P)."""
    n = n_states + 1
    P = np.eye(n)
    x = np.zeros(n)
    rng = np.random.default_rng(0)
    times = []
    for _ in range(steps):
        i = int(rng.integers(n_states))
        t0 = time.perf_counter()
        P[-1, -1] += 0.1
        pc = P[:, i] + P[:, -1]
        s = pc[i] + pc[-1]
        x += pc * ((float(rng.normal()) - x[i] - x[-1]) / s)
        P -= np.outer(pc, pc / s)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=1_000_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--long", type=int, default=10_000_000, help="also filter a stream this long, per 1 M chunk")
    args = ap.parse_args()
    print(f"machine: {machine()}")
    t0 = time.perf_counter()
    states, rewards, rounds = record_stream(args.steps, args.seed)
    changes = float(np.mean(states[1:] != states[:-1]))
    print(f"stream: {len(states):,} steps from {rounds} SQKF training rounds (seed {args.seed}), "
          f"{len(np.unique(states))} distinct states, state changes on {changes:.1%} of steps "
          f"(recorded in {time.perf_counter() - t0:.1f} s)")
    RewardFilter(8192).run(states[:1000], rewards[:1000])  # compile
    times = []
    for _ in range(args.repeats):
        f = RewardFilter(8192)
        t0 = time.perf_counter()
        f.run(states, rewards)
        times.append(time.perf_counter() - t0)
    med = statistics.median(times)
    tracemalloc.start()
    f = RewardFilter(8192)
    f.run(states, rewards)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    print(f"sparse exact filter, |S| = 8192: median {med / len(states) * 1e6:.2f} µs/step amortised "
          f"(runs: {', '.join(f'{t:.2f}' for t in times)} s), {f.n_visited} states in the covariance, "
          f"filter state {f.nbytes / 2**20:.1f} MiB, traced peak {peak / 2**20:.1f} MiB, "
          f"process peak RSS {peak_rss_mb():.0f} MiB")
    sizes = [64, 128, 256, 512]
    fp = {n: dense_filterpy_step_seconds(n) for n in sizes}
    slope = np.polyfit(np.log(sizes), np.log([fp[n] for n in sizes]), 1)[0]
    extrap = fp[512] * (8192 / 512) ** slope
    print("dense filterpy KalmanFilter (predict + update), median per step: "
          + ", ".join(f"|S|={n}: {fp[n] * 1e3:.2f} ms" for n in sizes)
          + f"; fitted exponent {slope:.2f} → |S| = 8192 extrapolated {extrap:.0f} s/step, "
            f"{extrap * len(states) / 86400:.0f} days for this stream (exponent 3 in theory)")
    if args.long > len(states):
        lstates, lrewards, lrounds = record_stream(args.long, args.seed)
        f = RewardFilter(8192)
        chunk = 1_000_000
        parts = []
        for a in range(0, len(lstates), chunk):
            t0 = time.perf_counter()
            f.run(lstates[a:a + chunk], lrewards[a:a + chunk])
            parts.append((a + chunk, (time.perf_counter() - t0) / chunk * 1e6, f.n_visited))
        print(f"long stream: {len(lstates):,} steps ({lrounds} rounds); µs/step per 1 M chunk (visited states): "
              + ", ".join(f"{us:.1f} ({v})" for _, us, v in parts)
              + f"; overall {sum(us for _, us, _ in parts) / len(parts):.2f} µs/step, "
                f"filter state {f.nbytes / 2**20:.1f} MiB")
    r1 = dense_rank1_step_seconds(8192)
    print(f"dense rank-1 textbook form at |S| = 8192 (P = 8193² float64 = {8193**2 * 8 / 2**20:.0f} MiB): "
          f"median {r1 * 1e3:.0f} ms/step measured → {r1 * len(states) / 3600:.1f} h for this stream; "
          f"speed-up of the sparse filter {r1 / (med / len(states)):.0f}×")


if __name__ == "__main__":
    main()
