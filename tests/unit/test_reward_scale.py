"""The scale of the average global reward per round (§4.3, Fig 4.4, Fig 4.10) as eq 3.15–3.18
bound it: the distance term telescopes over a round."""

from __future__ import annotations

import math

import numpy as np
import pytest

from world.config import WorldConfig
from learning.training.reward_scale import (average_reward_bound, longest_start_distance, needed_start_distance,
                                           reward_budget)
from learning.training.trainer import make_trainer
from learning.training.variants import learner_config


def test_the_distance_term_summed_over_a_round_is_c_d_times_the_distance_gained():
    """Eq 3.15: Σ_t c_d·(Dist_old − Dist_new) telescopes to c_d·(D_start − D_end), whatever
    path the box took (a recorded round of untrained SQKF, seed 5)."""
    cfg = WorldConfig(max_steps=400)
    trainer = make_trainer(cfg, learner_config("sqkf", 3), seed=5)
    trace = trainer.run_round(record=True).trace
    d = np.hypot(trace.poses[:, 0] - trace.goal[0], trace.poses[:, 1] - trace.goal[1])
    assert trace.terms[:, 0].sum() == pytest.approx(cfg.c_d * (d[0] - d[-1]), abs=1e-9)


def test_the_thesis_world_is_too_small_for_fig_4_10s_average_reward():
    """Fig 4.9–4.10: ≈ 300 steps at an average global reward of ≈ 1.5. With §3.4.4's c_d = 0.5,
    w = (0.7, 0.05, 0.25) that needs a start ≥ (1.5 − 0.005 − 0.2625)·300/0.35 ≈ 1,056 units
    from the goal; in the 950 × 700 world a 120 × 80 box's centre is at most
    √(830² + 620²) ≈ 1,036 units from any goal."""
    cfg = WorldConfig()
    assert needed_start_distance(1.5, 300, cfg) == pytest.approx(1056.43, abs=0.01)
    assert longest_start_distance(cfg) == pytest.approx(math.hypot(830, 620))
    assert needed_start_distance(1.5, 300, cfg) > longest_start_distance(cfg)


def test_fig_4_4s_trained_average_reward_needs_a_start_across_the_world():
    """Fig 4.4/4.3: 1.15 after training at ≈ 300 steps is only within the bound for a start
    ≥ ≈ 756 units from the goal, three quarters of the world's diagonal."""
    cfg = WorldConfig()
    assert average_reward_bound(756.43, 300, cfg) == pytest.approx(1.15, abs=1e-4)
    assert average_reward_bound(500.0, 300, cfg) < 1.15


def test_a_rounds_average_reward_is_its_progress_rotation_and_obstacle_parts():
    """Eq 3.18 with eq 3.15 telescoped: the average reward per round (§4.3) of recorded rounds
    is w1·c_d·(D_start − D_end)/steps plus w2 and w3 times the round's mean rotation and
    obstacle terms (untrained SQKF, seed 6; the trainer's own reward sums are the reference)."""
    cfg = WorldConfig(max_steps=300)
    trainer = make_trainer(cfg, learner_config("sqkf", 3), seed=6)
    rounds = [trainer.run_round(record=True) for _ in range(4)]
    d = [np.hypot(*(r.trace.poses[[0, -1], :2] - r.trace.goal).T) for r in rounds]
    budget = reward_budget(np.array([x[0] for x in d]), np.array([x[1] for x in d]), np.array([r.steps for r in rounds]),
                           np.array([r.trace.terms.mean(0) for r in rounds]), cfg)
    assert budget["average_reward"] == pytest.approx(np.mean([r.average_reward for r in rounds]), abs=1e-9)
    assert budget["progress"] + budget["rotation"] + budget["obstacle"] == pytest.approx(budget["average_reward"])
