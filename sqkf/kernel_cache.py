"""Fill numba's on-disk cache with every compiled kernel, once, before processes start in parallel.

Every kernel is compiled with ``cache=True``, so the first process that calls one compiles it and
the rest load it. On a fresh clone nothing is cached yet, and processes started together (the test
suite's workers, an experiment's pool, the env and a trainer) would each compile the same kernels
at once: about 45 s of CPU each for the trainer's alone. ``make test`` and ``make run`` run this
module first (``python -m sqkf.kernel_cache``): it plays a short round of every learner as an
experiment plays it, steps the env's world, and runs the planner's search and the optimal bound on a
trap, which between them reach every kernel. With a warm cache it only loads them (a few seconds).
"""

from __future__ import annotations

from kernels.loading import install_numba_hooks
from sqkf.threads import single_thread_blas

single_thread_blas()  # before numpy loads
install_numba_hooks()  # compiled as the processes `sqkf` starts load them

import sys
import time

import numpy as np

__all__ = ["warm", "main"]


def warm() -> list[str]:
    """Call every kernel once; the names of what was run, in order."""
    from learning.options import LEARNERS
    from learning.planning.box_planner import BoxPlanner
    from learning.training.optimal import optimal_steps
    from learning.training.experiment import Protocol, run_protocol
    from learning.training.variants import learner_config
    from world.config import WorldConfig
    from world.kinematic import World
    from world.scenario import TRAP_BOX, TRAP_CUP, TRAP_GOAL

    done = []
    short = WorldConfig(max_steps=40, dynamic_rate=0.05)
    for learner in LEARNERS:
        run_protocol(short, learner_config(learner, short.n_robots), Protocol(untrained=1, train=1, trained=1, seed=0))
        done.append(f"trainer: {learner}")
    five = short.model_copy(update={"n_robots": 5})  # the fourth and fifth robots' filters in information form
    run_protocol(five, learner_config("sqkf", 5), Protocol(untrained=1, train=1, trained=1, seed=0))
    done.append("trainer: sqkf, five robots")
    world = World(short)
    world.reset(0)
    world.step([0, 1, 2])
    done.append("env: the kinematic world")
    trap = WorldConfig(max_steps=40, n_obstacles=0)
    world = World(trap)
    world.reset(0)
    world.set_layout(TRAP_BOX, TRAP_GOAL, TRAP_CUP)  # the planner has to search its way out
    BoxPlanner(trap).plan(TRAP_BOX, TRAP_GOAL, np.asarray(TRAP_CUP))
    done.append("planner: the escape search")
    optimal_steps(world, max_nodes=2_000)
    done.append("the optimal bound")
    return done


def main() -> int:
    t0 = time.monotonic()
    done = warm()
    print(f"numba kernels cached ({len(done)} warm-up runs, {time.monotonic() - t0:.1f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
