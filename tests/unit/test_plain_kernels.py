"""Robots carry no compiler (issue #28): a robot process learns and chooses with the plain
arithmetic (`learning.learners.plain`), the trainer with the compiled one. Both are the
thesis's equations (eq 3.6, 3.7, 3.19, 4.1, 4.2, §4.2.2) in the same order on the same numbers,
so the same seed gives the same draws, the same rounds and the same tables."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from kernels import rng as compiled_rng
from kernels.rng_state import new_state
from learning.compiled.noise import noise_parameters as compiled_noise
from learning.learners import make_team
from learning.learners import plain
from learning.training.stepwise import play_round
from learning.training.trainer import Trainer
from learning.training.variants import learner_config
from robot_model.perception import state_of as plain_state
from world.config import WorldConfig
from world.kinematic import World
from world.perception import state_of as compiled_state

WORLD = WorldConfig(max_steps=300, dynamic_rate=0.02)  # obstacles come and go: the state changes often
VARIANTS = ["independent", "team", "sqkf", "sqkf-state", "sequential", "hysteretic", "lenient", "distributed", "iqkf"]


def _same_arrays(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> None:
    assert a.keys() == b.keys()
    for name in a:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)


@pytest.mark.parametrize("variant", VARIANTS)
def test_a_plain_team_plays_the_compiled_teams_rounds_and_ends_with_its_tables(variant):
    """Same seed, plain against compiled: every action, reward and box pose of three rounds,
    then every array (Q-tables, visit counts, τ, PRNG states, the Kalman filters)."""
    cfg = learner_config(variant, WORLD.n_robots)
    plays = []
    for kernels in ("compiled", "plain"):
        world, team = World(WORLD, seed=11), make_team(cfg, seed=11, kernels=kernels)
        plays.append(([play_round(world, team) for _ in range(3)], team))
    (fast_rounds, fast_team), (plain_rounds, plain_team) = plays
    for fast, slow in zip(fast_rounds, plain_rounds):
        np.testing.assert_array_equal(fast.actions, slow.actions)
        np.testing.assert_array_equal(fast.rewards, slow.rewards)
        np.testing.assert_array_equal(fast.poses, slow.poses)
    for fast, slow in zip(fast_team, plain_team):
        _same_arrays(fast.arrays(), slow.arrays())


@pytest.mark.parametrize("variant", ["independent", "team", "sqkf", "sqkf-state"])
def test_plain_robots_learn_the_tables_the_compiled_trainer_exports(variant):
    """§6.4: what the trainer's compiled round loop learns is what robots running the plain
    arithmetic learn from the same rounds: the same tables, round by round."""
    cfg = learner_config(variant, WORLD.n_robots)
    trainer = Trainer(WORLD, cfg, seed=5)
    world, team = World(WORLD, seed=5), make_team(cfg, seed=5, kernels="plain")
    for _ in range(2):
        fast = trainer.run_round(record=True)
        slow = play_round(world, team)
        np.testing.assert_array_equal(fast.trace.actions, slow.actions)
    for exported, robot in zip(trainer.team.learners(), team):
        _same_arrays(exported.arrays(), robot.arrays())


def test_the_plain_generator_draws_the_compiled_generators_numbers():
    """§3.5.1: every robot of a team draws the same exploration numbers from a shared seed,
    whichever arithmetic it runs."""
    a, b = new_state(2008), new_state(2008)
    assert [compiled_rng.uniform(a) for _ in range(500)] == [plain.uniform(b) for _ in range(500)]
    assert [compiled_rng.randint(a, 7) for _ in range(500)] == [plain.randint(b, 7) for _ in range(500)]
    np.testing.assert_array_equal(a, b)


@given(st.lists(st.floats(-1e3, 1e3), min_size=2, max_size=260), st.integers(0, 800), st.booleans(),
       st.integers(0, 2**31))
def test_the_noise_estimate_is_the_same_sum_on_both_sides(values, t, masked, seed):
    """§4.2.2.3: μ and σ² of the increments of the last n values of b̂ (a ring), taken left to right."""
    history = np.array(values)
    counted = (np.random.default_rng(seed).random(len(values)) < 0.7).astype(float) if masked else np.zeros(0)
    assert plain.noise_parameters(history, t, 0.1, 0.2, 1e-9, counted) == \
        compiled_noise(history, t, 0.1, 0.2, 1e-9, counted)


@given(st.floats(0, 950), st.floats(0, 700), st.floats(-10, 10), st.floats(0, 950), st.floats(0, 700),
       st.lists(st.tuples(st.floats(-50, 1000), st.floats(-50, 750), st.floats(10, 35)), max_size=12))
def test_a_robot_perceives_the_state_the_trainer_computes(bx, by, ba, gx, gy, obstacles):
    """§3.4.3.1: the 13-bit state from the plain perception equals the compiled one."""
    box, goal = (bx, by, ba), (gx, gy)
    assert plain_state(box, goal, obstacles, 72.0) == compiled_state(box, goal, np.array(obstacles).reshape(-1, 3), 72.0)


def test_the_state_at_a_heading_of_minus_zero_and_whole_turns():
    """Eq 3.11's wrap to [0°, 360°): −1e-17 % 360 rounds to 360, which is bin 0, on both sides."""
    for ba in (0.0, -0.0, -1e-17, 2 * math.pi, -2 * math.pi, math.pi):
        box = (400.0, 300.0, ba)
        assert plain_state(box, (400.0 + 100.0, 300.0), [], 72.0) == compiled_state(box, (500.0, 300.0),
                                                                                    np.zeros((0, 3)), 72.0)


def test_a_robot_process_loads_no_compiler():
    """Issue #28: a robot's command line, its learner (every kind) and its agent import no numba."""
    probe = ("import sys\n"
             "from sqkf.cli import build_parser\nbuild_parser()\n"
             "import robot_agent.process as p\n"
             "from learning.training.variants import learner_config\n"
             f"for v in {VARIANTS!r}:\n"
             "    lr = p.robot_learner(learner_config(v, 3), 1, 0, None)\n"
             "    lr.select(5, (2,) if lr.sequential else ())\n"
             "    lr.learn(5, (2, 3, 1), 0.5, 7, False)\n"
             "print(sorted(m for m in sys.modules if m.split('.')[0] in ('numba', 'llvmlite', 'scipy')))\n")
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120, check=True)
    assert done.stdout.strip() == "[]"
