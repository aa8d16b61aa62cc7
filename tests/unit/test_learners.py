"""The learners: eq 3.6/3.7 (independent Q), eq 3.19 and joint agreement (team Q),
§4.2.1 action exclusion and eq 4.1/4.2 (SQKF)."""

from __future__ import annotations

import itertools

import numpy as np
import pydantic
import pytest

from kernels import rng as prng
from learning.learners import LEARNER_KINDS, LearnerConfig, make_team
from learning.learners.joint import n_prefixes, prefix_code
from learning.compiled.selection import boltzmann_index, glie_probability, q_update


def test_q_update_follows_eq_3_7():
    """eq 3.7: Q = (1 − η)Q + η(r + β max Q(s′)) = 0.2·0 + 0.8·(1 + 0.9·2) = 2.24."""
    table = np.zeros((2, 3))
    table[1] = (0.5, 2.0, -1.0)
    q_update(table, 0, 1, 1.0, 1, 0.8, 0.9, False)
    assert table[0, 1] == pytest.approx(2.24)


def test_q_update_does_not_bootstrap_past_the_goal():
    table = np.zeros((2, 3))
    table[1] = 5.0
    q_update(table, 0, 0, 1.0, 1, 0.8, 0.9, True)
    assert table[0, 0] == pytest.approx(0.8)


def test_boltzmann_frequencies_follow_eq_3_6():
    """eq 3.6 / 4.1: P(a_k) = e^{Q_k/τ} / Σ e^{Q_l/τ}, checked on 40,000 seeded draws."""
    values = np.array([0.0, 1.0, 2.0])
    state = prng.new_state(12)
    draws = np.bincount([boltzmann_index(values, 0.9, state) for _ in range(40_000)], minlength=3) / 40_000
    expected = np.exp(values / 0.9) / np.exp(values / 0.9).sum()
    np.testing.assert_allclose(draws, expected, atol=0.01)


def test_boltzmann_with_vanishing_tau_is_greedy_without_overflow():
    """§4.2.1's τ schedule drives τ → 0: the draw must become argmax, not NaN."""
    state = prng.new_state(3)
    assert {boltzmann_index(np.array([1.0, 50.0, 3.0]), 1e-9, state) for _ in range(100)} == {1}


@pytest.mark.parametrize("visits, expected", [(1, 0.9), (3, 0.3), (9, 0.1), (100, 0.1)])
def test_glie_probability_follows_eq_3_19(visits, expected):
    """eq 3.19 with c_r = 0.9, P_threshold = 0.1: c_r/n(s) until it falls to the threshold."""
    assert glie_probability(visits, 0.9, 0.1) == pytest.approx(expected)


def test_sqkf_robot_never_takes_an_action_already_taken():
    """§4.2.1: Δ_i = Λ_i − Ψ; robot 3 after (a1, a2) chooses only among a3..a6."""
    robot = make_team(LearnerConfig(kind="sqkf"), seed=1)[2]
    picks = {robot.select(100, (0, 1)) for _ in range(2000)}
    assert picks == {2, 3, 4, 5}


def test_sqkf_selection_uses_the_entries_of_the_observed_prefix():
    """eq 4.1 on Q_i(s, a^1..a^i): robot 2 prefers the action its table rates highest after a1."""
    robot = make_team(LearnerConfig(kind="sqkf", sqkf_tau0=0.01), seed=2)[1]
    code, _ = prefix_code((0, 4))
    robot.table[7, code] = 5.0
    assert {robot.select(7, (0,)) for _ in range(50)} == {4}
    assert len({robot.select(7, (1,)) for _ in range(200)}) > 1


def test_sqkf_table_widths_count_distinct_action_tuples():
    """Q_i(s, a^1..a^i) over distinct actions: 6, 30, 120 entries per state for robots 1-3."""
    team = make_team(LearnerConfig(kind="sqkf"), seed=0)
    assert [lr.table.shape[1] for lr in team] == [6, 30, 120]


@pytest.mark.parametrize("length", [1, 2, 3, 5])
def test_prefix_codes_number_every_distinct_tuple_once(length):
    codes = {prefix_code(p)[0] for p in itertools.permutations(range(6), length)}
    assert codes == set(range(n_prefixes(length)))


def test_prefix_with_a_repeated_action_is_refused():
    with pytest.raises(ValueError, match="already taken"):
        prefix_code((2, 2))


def test_sqkf_tau_decays_by_0_999_each_step():
    """§4.2.1's schedule, when eq 4.1 is read with a temperature: τ starts at 0.99 and
    τ ← τ·0.999 after every step."""
    robot = make_team(LearnerConfig(kind="sqkf", kalman=False, sqkf_tau0=0.99, sqkf_tau_decay=0.999), seed=0)[0]
    for _ in range(10):
        robot.learn(0, (1,), 0.0, 0, False)
    assert robot.tau[0] == pytest.approx(0.99 * 0.999 ** 10)


@pytest.mark.parametrize("index", ["entry", "state"])
def test_sqkf_learns_from_the_filtered_reward(index):
    """§4.2.2.2: eq 4.2 uses x_t(i), not g_t. First step: r̂ = g·1/(1 + 1 + σ²) for x0 = 0, P0 = I,
    whether x is indexed by the robot's entry or by the world state."""
    robot = make_team(LearnerConfig(kind="sqkf", kalman_index=index, learning_rate=0.3), seed=0)[0]
    used = robot.learn(3, (0, 1, 2), 2.1, 4, False)
    assert used == pytest.approx(2.1 * 1.0 / (1.0 + 1.0 + 0.1))
    assert robot.table[3, 0] == pytest.approx(0.3 * used)


def test_sqkf_defaults_are_its_own_and_the_others_keep_chapter_3s():
    """Chapter 4 gives SQKF no η (eq 4.2): its default is its own, not §3.4.4's 0.8, which
    the Chapter 3 learners keep; eq 4.1 is printed without τ, so τ ≡ 1; a value given wins."""
    sqkf, independent = LearnerConfig(kind="sqkf"), LearnerConfig(kind="independent")
    assert sqkf.learning_rate != 0.8 and (sqkf.sqkf_tau0, sqkf.sqkf_tau_decay) == (1.0, 1.0)
    assert (independent.learning_rate, independent.discount) == (0.8, 0.9)
    assert LearnerConfig(kind="sqkf", learning_rate=0.5).learning_rate == 0.5


def test_team_q_copies_agree_on_every_joint_action():
    """§3.5.1: every robot must arrive at the same joint action (shared seed, same updates)."""
    team = make_team(LearnerConfig(kind="team"), seed=9)
    rng = np.random.default_rng(0)
    s = 0
    for _ in range(500):
        joints = {lr.select_joint(s) for lr in team}
        assert len(joints) == 1
        joint = joints.pop()
        acts = [(joint // 6 ** (2 - i)) % 6 for i in range(3)]
        s2 = int(rng.integers(64))
        reward = float(rng.normal())  # one global reward for the whole team
        for lr in team:
            lr.learn(s, acts, reward, s2, False)
        s = s2


def test_independent_q_random_actions_are_uniform():
    """§3.4.3.5: with random-action probability 1 every action is equally likely."""
    robot = make_team(LearnerConfig(kind="independent", random_action_probability=1.0), seed=4)[0]
    robot.table[0] = (100.0, 0, 0, 0, 0, 0)
    counts = np.bincount([robot.select(0) for _ in range(12_000)], minlength=6) / 12_000
    np.testing.assert_allclose(counts, 1 / 6, atol=0.015)


@pytest.mark.parametrize("kwargs, field", [({"kind": "sqkf", "n_robots": 7}, "n_robots"), ({"kind": "nope"}, "kind"),
                                           ({"learning_rate": 0.0}, "learning_rate"), ({"discount": 1.0}, "discount")])
def test_invalid_learner_config_names_the_field(kwargs, field):
    with pytest.raises(pydantic.ValidationError, match=field):
        LearnerConfig(**kwargs)


def test_state_outside_the_table_is_refused_and_nothing_changes():
    robot = make_team(LearnerConfig(kind="independent"), seed=0)[0]
    with pytest.raises(ValueError, match="next_state"):
        robot.learn(0, (1, 2, 3), 1.0, 9000, False)
    assert not robot.table.any()




@pytest.mark.parametrize("kind", sorted(LEARNER_KINDS))
def test_every_learner_kind_is_built_and_runs_under_its_own_name(kind):
    """§3.4-§4.2 and the extra learners: each kind of `LearnerConfig` has a class, a variant of
    its own name, and a team that selects a legal push (Fig 3.16's six) and learns a step."""
    from protocol.actions import N_ACTIONS
    from learning.training.variants import learner_config

    config = learner_config(kind, 3)
    assert config.kind == kind
    team = make_team(config, seed=11)
    for lr in team:
        lr.start_round()
    taken: list[int] = []
    for lr in team:
        a = lr.select(5, tuple(taken) if lr.sequential else ())
        assert 0 <= a < N_ACTIONS
        taken.append(a)
    for lr in team:
        lr.learn(5, tuple(taken), 0.5, 6, False)
