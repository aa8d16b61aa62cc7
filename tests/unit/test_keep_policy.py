"""The physical system's action policy (thesis §6.4): keep the previous action unless the
last reward fell below the threshold."""

from __future__ import annotations

from learning.learners import LearnerConfig, make_learner
from learning.learners.keep_policy import KeepUnlessPoorReward


class Scripted:
    """A learner edge: hands out scripted choices and records what it was asked."""

    kind, sequential = "scripted", True

    def __init__(self, choices: list[int]) -> None:
        self.choices, self.asked, self.learned = list(choices), 0, []

    def start_round(self) -> None: ...

    def select(self, state, prefix=()):
        self.asked += 1
        return self.choices.pop(0)

    def learn(self, state, actions, reward, next_state, terminal):
        self.learned.append(reward)
        return reward


def test_the_previous_action_is_kept_while_the_reward_stays_at_or_above_the_threshold():
    inner = Scripted([3, 5])
    policy = KeepUnlessPoorReward(inner, threshold=0.5)
    assert policy.select(0) == 3  # first step: the learner chooses
    policy.learn(0, (3,), 0.9, 1, False)
    assert policy.select(1) == 3 and policy.kept == 1  # good reward: kept
    policy.learn(1, (3,), 0.2, 2, False)
    assert policy.select(2) == 5 and inner.asked == 2  # poor reward: the learner chooses again
    assert inner.learned == [0.9, 0.2]  # learning is unchanged


def test_a_kept_action_another_robot_took_first_is_chosen_afresh():
    """SQKF: a robot never repeats an action already in the list (§4.2.1)."""
    inner = Scripted([2, 4])
    policy = KeepUnlessPoorReward(inner, threshold=0.0)
    policy.select(0)
    policy.learn(0, (2,), 1.0, 1, False)
    assert policy.select(1, prefix=(2,)) == 4


def test_it_wraps_a_real_learner_and_starts_each_round_fresh():
    policy = KeepUnlessPoorReward(make_learner(LearnerConfig(kind="sqkf"), 0, 3), threshold=0.1)
    assert policy.kind == "sqkf" and policy.sequential
    a = policy.select(5)
    policy.learn(5, (a, 0, 1), 1.0, 6, False)
    policy.start_round()
    assert policy.last_action is None and policy.last_reward is None
