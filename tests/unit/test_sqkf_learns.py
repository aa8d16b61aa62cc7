"""SQKF learns (thesis §4.3, Fig 4.3/4.4): on the same seeded evaluation layouts, robots
that start from trained tables need fewer steps and earn a higher average global reward
than robots that start from zero tables, alone and with §2.5's planner above them."""

from __future__ import annotations

import pytest

from world.config import WorldConfig
from learning.training.experiment import Protocol, run_protocol
from learning.training.variants import learner_config


@pytest.mark.long
@pytest.mark.parametrize("variant, train", [("sqkf", 1000), ("sqkf+planner", 300)])
def test_trained_sqkf_takes_fewer_steps_and_earns_more_than_untrained(variant, train):
    """Fig 4.3/4.4 at a small scale: 30 untrained, ``train`` training and 30 trained rounds, seed 3."""
    summary = run_protocol(WorldConfig(), learner_config(variant, 3), Protocol(30, train, 30, seed=3))
    before, after = summary["untrained"], summary["trained"]
    assert after["steps_mean"] < 0.7 * before["steps_mean"]
    assert after["avg_reward_mean"] > before["avg_reward_mean"]
    assert after["success_rate"] >= before["success_rate"]


def test_the_literal_reading_does_not_learn():
    """The named ablation `sqkf-state` (the filter indexed by world state, η = 0.8 of §3.4.4,
    τ restarted each round): trained rounds are no shorter than untrained ones — the reason
    the default reading is another (docs/architecture.md §8)."""
    summary = run_protocol(WorldConfig(), learner_config("sqkf-state", 3), Protocol(20, 150, 20, seed=3))
    assert summary["trained"]["steps_mean"] >= 0.9 * summary["untrained"]["steps_mean"]
