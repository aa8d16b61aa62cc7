"""The joint-action Gymnasium environment (issue #10 item 1): Gymnasium's own checker, its
registration, and the joint action's digits (robot 0 the least significant)."""

from __future__ import annotations

import gymnasium as gym
import pytest
from gymnasium.utils.env_checker import check_env

from world.config import WorldConfig
from world.gym_env import ENV_ID, JointBoxPushingEnv


@pytest.mark.parametrize("action", ["discrete", "multidiscrete"])
@pytest.mark.parametrize("observation", ["state", "continuous"])
def test_gymnasiums_check_env_passes(action, observation):
    env = gym.make(ENV_ID, config={"max_steps": 50}, observation=observation, action=action,
                   render_mode="rgb_array")
    check_env(env.unwrapped, skip_render_check=False)  # made through its spec, so render modes are checked too


def test_the_registered_id_makes_the_environment():
    env = gym.make(ENV_ID, config={"max_steps": 30})
    obs, _ = env.reset(seed=3)
    assert env.observation_space.contains(obs)
    env.close()


def test_a_joint_action_is_each_robots_push_in_base_six():
    env = JointBoxPushingEnv(WorldConfig(max_steps=30))
    assert env.joint(0) == [0, 0, 0]
    assert env.joint(1 + 6 * 2 + 36 * 5) == [1, 2, 5]
    with pytest.raises(ValueError, match="action"):
        env.joint(6 ** 3)


def test_a_round_runs_to_its_cap_with_the_same_rewards_for_the_same_seed():
    def rollout() -> list[float]:
        env = JointBoxPushingEnv(WorldConfig(max_steps=40))
        env.reset(seed=11)
        env.action_space.seed(11)
        rewards, done = [], False
        while not done:
            _, r, term, trunc, _ = env.step(env.action_space.sample())
            rewards.append(r)
            done = term or trunc
        return rewards
    a = rollout()
    assert a == rollout() and len(a) <= 40
