"""The extra tabular learners (issue #10 item 2; docs/architecture.md §4) on the repeated
matrix games that separate them (Claus & Boutilier, AAAI 1998): the climbing game, whose
optimum (a, a) = 11 sits next to the −30 penalties, and the penalty game with k = −100,
whose two optima (a, a) and (c, c) = 10 are each one miscoordination away from k.
Known outcomes (Matignon, Laurent & Le Fort-Piat 2012): independent Q settles on a safe,
suboptimal joint action; hysteretic, lenient and distributed Q reach an optimum in these
deterministic games; VDN's sum Q_1 + Q_2 cannot represent the climbing game's payoffs."""

from __future__ import annotations

import numpy as np
import pytest

from learning.learners import LearnerConfig, make_learner, make_team

CLIMBING = np.array([[11, -30, 0], [-30, 7, 6], [0, 0, 5]], dtype=float)
PENALTY = np.array([[10, 0, -100], [0, 2, 0], [-100, 0, 10]], dtype=float)
SEEDS = range(10)


def greedy_payoff(kind: str, game: np.ndarray, seed: int, episodes: int = 6000, **overrides: float) -> float:
    """Two robots, one state, three actions; each episode one joint action and its payoff.
    Boltzmann τ = 10 suits payoffs of tens (eq 3.6); afterwards each robot acts greedily."""
    params = {"learning_rate": 0.1, "hysteretic_beta": 0.01, **overrides}
    cfg = LearnerConfig(kind=kind, n_robots=2, n_states=1, n_actions=3, discount=0.0, tau=10.0,
                        random_action_probability=0.2, **params)
    team = make_team(cfg, seed)
    for _ in range(episodes):
        joint = [lr.select(0) for lr in team]
        for lr in team:
            lr.learn(0, joint, float(game[joint[0], joint[1]]), 0, True)
    greedy = [lr.greedy(0) if hasattr(lr, "greedy") else int(np.argmax(lr.table[0])) for lr in team]
    return float(game[greedy[0], greedy[1]])


def optimal_runs(kind: str, game: np.ndarray) -> int:
    best = game.max()
    return sum(greedy_payoff(kind, game, seed) == best for seed in SEEDS)


@pytest.mark.parametrize("game", [CLIMBING, PENALTY], ids=["climbing", "penalty"])
def test_independent_q_settles_on_a_safe_suboptimal_joint_action(game):
    assert optimal_runs("independent", game) <= 1


@pytest.mark.parametrize("kind", ["hysteretic", "lenient", "distributed"])
@pytest.mark.parametrize("game", [CLIMBING, PENALTY], ids=["climbing", "penalty"])
def test_optimistic_independent_learners_reach_the_optimum(kind, game):
    assert optimal_runs(kind, game) >= 8


def test_vdn_cannot_represent_the_climbing_game():
    assert optimal_runs("vdn", CLIMBING) <= 2


def test_vdn_learners_share_one_error_per_step():
    """Tabular VDN: δ = r + γΣ max Q_i(s′) − Σ Q_i(s, a_i), the same δ for every robot, each
    table taking α/n of it so that Q_tot = Σ Q_i moves by α·δ."""
    cfg = LearnerConfig(kind="vdn", n_robots=2, n_states=2, n_actions=3, learning_rate=0.5, discount=0.9)
    a, b = make_team(cfg, 0)
    a.table[0, 1], b.table[0, 2], a.table[1, 0], b.table[1, 1] = 1.0, 2.0, 4.0, 3.0
    a.learn(0, (1, 2), 5.0, 1, False)
    b.learn(0, (1, 2), 5.0, 1, False)
    delta = 5.0 + 0.9 * (4.0 + 3.0) - (1.0 + 2.0)
    assert a.table[0, 1] == pytest.approx(1.0 + 0.5 * delta / 2)  # α/n each: the sum moves by α·δ
    assert b.table[0, 2] == pytest.approx(2.0 + 0.5 * delta / 2)


def test_hysteretic_q_learns_slowly_from_bad_news():
    """Q += α·δ for δ ≥ 0 and β·δ for δ < 0 (Matignon et al. 2007)."""
    cfg = LearnerConfig(kind="hysteretic", n_robots=1, n_states=1, n_actions=2, learning_rate=0.5,
                        hysteretic_beta=0.1)
    lr = make_learner(cfg, 0, 0)
    lr.learn(0, (0,), 10.0, 0, True)
    assert lr.table[0, 0] == pytest.approx(5.0)
    lr.learn(0, (0,), 0.0, 0, True)
    assert lr.table[0, 0] == pytest.approx(4.5)


def test_independent_q_with_the_filter_learns_from_the_filtered_reward():
    """The ablation: eq 3.7 on r̂ of §4.2.2, indexed by the learner's entry (s, aⁱ). First step,
    P0 = I, μ = 0: g = r(i) + b with prior variances 1 (r) and 1 + σ² (b after the process
    noise), so r̂(i) = g · 1 / (1 + 1 + σ²)."""
    cfg = LearnerConfig(kind="iqkf", n_robots=2, n_states=4, n_actions=6, learning_rate=1.0, kalman_var0=0.1)
    lr = make_learner(cfg, 1, 0)
    used = lr.learn(2, (0, 3), 1.1, 3, True)
    assert used == pytest.approx(1.1 / (2.0 + 0.1))
    assert lr.table[2, 3] == pytest.approx(used)


def test_independent_q_with_the_filter_credits_each_of_its_actions_apart():
    """§4.2.2 with C_t at the learner's own entry: two pushes tried in one state, with rewards
    1 and 3, get filtered rewards in that order (indexed by the world state, as the ablation
    once was, every push in a state shares one r̂)."""
    cfg = LearnerConfig(kind="iqkf", n_robots=1, n_states=2, n_actions=6, learning_rate=1.0)
    lr = make_learner(cfg, 0, 0)
    for _ in range(20):
        lr.learn(0, (1,), 1.0, 0, False)
        lr.learn(0, (4,), 3.0, 0, False)
    assert lr.filter.estimate(0, 4) - lr.filter.estimate(0, 1) == pytest.approx(2.0, abs=0.05)


@pytest.mark.parametrize("kind", ["hysteretic", "lenient", "distributed", "vdn", "iqkf"])
def test_every_new_learner_saves_and_restores_its_state(kind):
    cfg = LearnerConfig(kind=kind, n_robots=2, n_states=5, n_actions=6)
    team = make_team(cfg, 3)
    for t in range(40):
        joint = [lr.select(t % 5) for lr in team]
        for lr in team:
            lr.learn(t % 5, joint, float(t % 3) - 1.0, (t + 1) % 5, False)
    copy = make_team(cfg, 99)
    for src, dst in zip(team, copy):
        dst.load_arrays(src.arrays())
        for name, arr in src.arrays().items():
            np.testing.assert_array_equal(dst.arrays()[name], arr, err_msg=f"{kind}: {name}")


def test_a_robot_process_refuses_vdn_with_a_way_out():
    """VDN's error needs every robot's table: training is centralised, so a lone robot process cannot learn it."""
    from robot_agent.process import robot_learner

    with pytest.raises(ValueError, match="centrally"):
        robot_learner(LearnerConfig(kind="vdn"), 0, 0, None)
