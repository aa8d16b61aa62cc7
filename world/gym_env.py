"""The box-pushing world as one Gymnasium environment over the team's joint action, for
single-agent tooling and Gymnasium's ``check_env``: a thin joint wrapper beside the PettingZoo
API. Action: one of 6ⁿ joint pushes (robot 0 the
least significant digit), or a MultiDiscrete of n pushes; observation and reward as in
`world.marl_env`; seeding only through ``reset(seed=…)``.

``gymnasium.make("sqkf/BoxPushing-v0")`` builds it once this module is imported
(`register_envs` is idempotent)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from world.config import WorldConfig
from protocol.actions import N_ACTIONS
from world.marl_env import BoxPushingEnv

__all__ = ["JointBoxPushingEnv", "register_envs", "ENV_ID"]

ENV_ID = "sqkf/BoxPushing-v0"


class JointBoxPushingEnv(gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, config: WorldConfig | dict | None = None, observation: str = "state",
                 action: str = "discrete", render_mode: str | None = None) -> None:
        if action not in ("discrete", "multidiscrete"):
            raise ValueError(f"action: 'discrete' or 'multidiscrete', not {action!r}")
        cfg = WorldConfig(**config) if isinstance(config, dict) else config
        self.team = BoxPushingEnv(cfg, observation=observation, render_mode=render_mode)
        self.render_mode = render_mode
        n = self.team.config.n_robots
        self.n_robots, self.action_kind = n, action
        self.action_space = (spaces.Discrete(N_ACTIONS ** n) if action == "discrete"
                             else spaces.MultiDiscrete([N_ACTIONS] * n))
        self.observation_space = self.team.observation_space(self.team.possible_agents[0])

    def joint(self, action: Any) -> list[int]:
        """The robots' pushes of a joint action (robot 0 the least significant base-6 digit)."""
        if self.action_kind == "multidiscrete":
            pushes = [int(a) for a in np.asarray(action).reshape(-1)]
            if len(pushes) != self.n_robots:
                raise ValueError(f"action: {len(pushes)} pushes for {self.n_robots} robots")
            return pushes
        code = int(action)
        if not 0 <= code < N_ACTIONS ** self.n_robots:
            raise ValueError(f"action: {code} outside 0..{N_ACTIONS ** self.n_robots - 1}")
        return [(code // N_ACTIONS ** i) % N_ACTIONS for i in range(self.n_robots)]

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[Any, dict]:
        super().reset(seed=seed)
        if seed is None and self.team.world.layout is None:
            seed = int(self.np_random.integers(2**31))  # a first reset without a seed still draws from ours
        obs, _ = self.team.reset(seed=seed, options=options)
        return obs[self.team.possible_agents[0]], {}

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict]:
        pushes = self.joint(action)
        agents = self.team.possible_agents
        obs, rewards, terms, truncs, infos = self.team.step(dict(zip(agents, pushes)))
        first = agents[0]
        observation = obs[first] if obs else self.team.world_observation()  # the round ended: no agents left
        return observation, rewards[first], terms[first], truncs[first], {**infos[first], "pushes": pushes}

    def render(self) -> np.ndarray | None:
        return self.team.render()

    def close(self) -> None:
        self.team.close()


def register_envs() -> None:
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point="world.gym_env:JointBoxPushingEnv", max_episode_steps=None)


register_envs()
