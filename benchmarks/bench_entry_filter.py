"""The entry-indexed reward filter (issue #15 item 2): each robot's filter over its own Q
entries (s, a¹..aⁱ), on streams recorded from real SQKF training, beside the dense filter
of the same model measured at small sizes and extrapolated; and its memory after a
10,000-round training run.

    python benchmarks/bench_entry_filter.py [--steps 1000000] [--rounds 10000]
"""

from __future__ import annotations

from sqkf.threads import single_thread_blas

single_thread_blas()  # before numpy loads

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from numba import njit

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_kalman import dense_filterpy_step_seconds  # noqa: E402  (the dense filter over n values + b)
from machine import machine, peak_rss_mb  # noqa: E402

from world.config import WorldConfig  # noqa: E402
from learning.learners import LearnerConfig  # noqa: E402
from learning.compiled.entry_filter import ef_needs_room, ef_step  # noqa: E402
from learning.learners.entry_filter import EntryFilter, ef_grown, ef_nbytes  # noqa: E402
from learning.compiled.joint import extend_code  # noqa: E402
from learning.learners.joint import n_prefixes  # noqa: E402
from learning.training.experiment import run_training  # noqa: E402
from learning.training.trainer import Trainer  # noqa: E402


@njit(cache=True)
def _codes(actions: np.ndarray, n_actions: int) -> np.ndarray:
    """Each robot's entry code (its prefix and own action) for every step."""
    out = np.empty(actions.shape, dtype=np.int64)
    for t in range(actions.shape[0]):
        code, taken = 0, 0
        for i in range(actions.shape[1]):
            a = actions[t, i]
            code = extend_code(code, taken, a, n_actions, i)
            taken |= 1 << a
            out[t, i] = code
    return out


def record_stream(config: LearnerConfig, steps: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """(states, entry codes per robot, global rewards) while an SQKF team trains."""
    trainer = Trainer(WorldConfig(), config, seed=seed)
    states, actions, rewards, rounds, total = [], [], [], 0, 0
    while total < steps:
        r = trainer.run_round(record=True)
        states.append(r.trace.states)
        actions.append(r.trace.actions)
        rewards.append(r.trace.rewards)
        total += r.steps
        rounds += 1
    acts = np.concatenate(actions)[:steps]
    return np.concatenate(states)[:steps], _codes(acts, config.n_actions), np.concatenate(rewards)[:steps], rounds


def replay(filters: list[EntryFilter], states: np.ndarray, codes: np.ndarray, rewards: np.ndarray) -> float:
    """Seconds to feed the whole stream to every robot's filter (room made as the trainer does)."""
    t0 = time.perf_counter()
    for i, f in enumerate(filters):
        _replay_one(f, states, codes[:, i], rewards)
    return time.perf_counter() - t0


def _replay_one(f: EntryFilter, states: np.ndarray, codes: np.ndarray, rewards: np.ndarray) -> None:
    start = 0
    while start < len(states):
        start = _run(f.f, states, codes, rewards, start)
        if start < len(states):
            f.f = ef_grown(f.f)


@njit(cache=True)
def _run(f, states: np.ndarray, codes: np.ndarray, rewards: np.ndarray, start: int) -> int:  # type: ignore[no-untyped-def]
    for t in range(start, states.shape[0]):
        if ef_needs_room(f):
            return t
        ef_step(f, states[t], codes[t], rewards[t])
    return states.shape[0]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=1_000_000)
    ap.add_argument("--rounds", type=int, default=10_000, help="training rounds for the memory figure")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    print(f"machine: {machine()}")
    config = LearnerConfig(kind="sqkf", arbitrate=True)
    t0 = time.perf_counter()
    states, codes, rewards, rounds = record_stream(config, args.steps, args.seed)
    same_state = float(np.mean(states[1:] == states[:-1]))
    new_entry = [float(np.mean((states[1:] != states[:-1]) | (codes[1:, i] != codes[:-1, i])))
                 for i in range(codes.shape[1])]
    print(f"stream: {len(states):,} steps of {rounds} SQKF training rounds (seed {args.seed}, recorded in "
          f"{time.perf_counter() - t0:.1f} s); the world state stays on {same_state:.0%} of steps; a robot's entry "
          f"changes on {', '.join(f'{v:.0%}' for v in new_entry)} of steps (robots 1..{codes.shape[1]})")
    widths = [n_prefixes(i + 1, config.n_actions) for i in range(config.n_robots)]

    def fresh() -> list[EntryFilter]:
        return [EntryFilter(config.n_states, w, min_var=config.kalman_min_var, change_var=config.kalman_change_var)
                for w in widths]

    replay(fresh(), states[:2000], codes[:2000], rewards[:2000])  # compile
    times = []
    for _ in range(args.repeats):
        filters = fresh()
        times.append(replay(filters, states, codes, rewards))
    med = statistics.median(times)
    print(f"entry filters of all {len(widths)} robots (widths {widths}): median {med / len(states) * 1e6:.2f} µs per "
          f"team step amortised (runs: {', '.join(f'{t:.2f}' for t in times)} s); entries seen "
          f"{[f.n_visited for f in filters]}, filter state {sum(f.nbytes for f in filters) / 2**20:.0f} MiB")
    sizes = [64, 128, 256, 512]
    fp = {n: dense_filterpy_step_seconds(n) for n in sizes}
    slope = np.polyfit(np.log(sizes), np.log([fp[n] for n in sizes]), 1)[0]
    full = config.n_states * widths[-1]
    extrap = fp[512] * (full / 512) ** slope
    print("dense filterpy filter of the same model, per step: "
          + ", ".join(f"N={n}: {fp[n] * 1e3:.2f} ms" for n in sizes)
          + f"; fitted exponent {slope:.2f} → robot {len(widths)}'s N = {full:,} entries extrapolated "
            f"{extrap:.1e} s/step (its covariance alone would be {(full + 1) ** 2 * 8 / 2**40:.1f} TiB)")
    trainer = Trainer(WorldConfig(), config, seed=args.seed)
    t0 = time.perf_counter()
    results = run_training(trainer, args.rounds)
    elapsed = time.perf_counter() - t0
    steps = sum(r.steps for r in results)
    efs = trainer.team.efs
    used = [ef_nbytes(f) for f in efs]
    blocks = [int((f.block_at >= 0).sum()) for f in efs]
    print(f"{args.rounds:,} training rounds ({steps:,} steps, {elapsed:.0f} s, filters inside the compiled loop): "
          f"filter state per robot {', '.join(f'{u / 2**20:.0f} MiB' for u in used)} "
          f"({sum(used) / 2**20:.0f} MiB in all; goal ≤ 512 MiB), visited states per robot {blocks}, "
          f"entries {[int(f.block_len.sum()) for f in efs]}; process peak RSS {peak_rss_mb():.0f} MiB")


if __name__ == "__main__":
    main()
