"""Physics world steps per second with 3 robots (issue #5), beside the kinematic world
stepped with the same seeded joint actions in the same run; and how much slower a pymunk
round is.

    python benchmarks/bench_physics.py [--steps 300] [--repeats 3]
"""

from __future__ import annotations

from sqkf.threads import single_thread_blas

single_thread_blas()

import argparse  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import machine  # noqa: E402

from world.backends import make_world  # noqa: E402
from world.config import WorldConfig  # noqa: E402


def rate(backend: str, steps: int, seed: int) -> tuple[float, float]:
    """(steps/s, simulated seconds per step) over ``steps`` steps of seeded random joint actions."""
    world = make_world(WorldConfig(backend=backend, max_steps=10**9))
    world.reset(seed)
    rng = np.random.default_rng(seed)
    actions = [rng.choice(6, size=3, replace=False).tolist() for _ in range(steps)]
    world.step(actions[0])  # warm-up: numba and pymunk first calls
    sim = 0.0
    t0 = time.perf_counter()
    for a in actions:
        world.step(a)
        sim += getattr(getattr(world, "last_trace", None), "sim_time", 0.0)
    return steps / (time.perf_counter() - t0), sim / steps


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    print(f"machine: {machine()}")
    kin, phys, sim = [], [], []
    for r in range(args.repeats):
        kin.append(rate("kinematic", args.steps * 100, r)[0])
        p, s = rate("physics", args.steps, r)
        phys.append(p)
        sim.append(s)
    k, p = statistics.median(kin), statistics.median(phys)
    print(f"kinematic world, 3 robots: {k:12,.0f} steps/s (median of {args.repeats})")
    print(f"physics world,   3 robots: {p:12,.1f} steps/s (median of {args.repeats}); "
          f"{statistics.median(sim):.1f} simulated s per step")
    print(f"a physics step costs {k / p:,.0f}× a kinematic one; a 5,000-step round: "
          f"{5000 / k:.2f} s kinematic vs {5000 / p / 60:.1f} min physics")


if __name__ == "__main__":
    main()
