"""The box-pushing world as a PettingZoo ``ParallelEnv`` (issue #10): agents ``robot_0 …``,
one of the six pushes of Fig 3.16 each per step, the 13-bit state code as observation
(or a continuous one), and the shared global reward of eq 3.18. It composes the env's
`World` with the robots' perception, as the trainer does; seeding is only through
``reset(seed=…)``, and nothing touches a global RNG."""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv

from world.config import WorldConfig
from world.kinematic import World
from protocol.actions import N_ACTIONS
from world.perception import state_of

__all__ = ["BoxPushingEnv", "parallel_env"]

N_STATES = 8192


class BoxPushingEnv(ParallelEnv):
    metadata = {"render_modes": ["rgb_array"], "name": "sqkf_box_pushing_v0"}

    def __init__(self, config: WorldConfig | None = None, observation: str = "state",
                 render_mode: str | None = None) -> None:
        if observation not in ("state", "continuous"):
            raise ValueError(f"observation: 'state' or 'continuous', not {observation!r}")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode: None or 'rgb_array', not {render_mode!r}")
        self.config = config or WorldConfig()
        self.observation_kind, self.render_mode = observation, render_mode
        self.possible_agents = [f"robot_{i}" for i in range(self.config.n_robots)]
        self.agents: list[str] = []
        self.world = World(self.config)
        self.np_random, self.np_random_seed = seeding.np_random(None)
        self._frames: list[tuple[float, float, float]] = []

    @functools.lru_cache(maxsize=None)  # the same object each call (PettingZoo's rule, for seeding)
    def observation_space(self, agent: str) -> spaces.Space:
        if self.observation_kind == "state":
            return spaces.Discrete(N_STATES)
        cfg = self.config
        # box x, y, cos α, sin α; goal Δx, Δy; nearest detected obstacle Δx, Δy, r (zeros when none)
        hi = np.array([cfg.width, cfg.height, 1, 1, cfg.width, cfg.height, cfg.width, cfg.height,
                       cfg.obstacle_radius_max], dtype=np.float32)
        lo = np.array([0, 0, -1, -1, -cfg.width, -cfg.height, -cfg.width, -cfg.height, 0], dtype=np.float32)
        return spaces.Box(lo, hi, dtype=np.float32)

    @functools.lru_cache(maxsize=None)
    def action_space(self, agent: str) -> spaces.Space:
        return spaces.Discrete(N_ACTIONS)

    def world_observation(self) -> Any:
        """What every robot observes now (they all see the same world)."""
        w = self.world
        obstacles = w.obstacles[w.active]
        if self.observation_kind == "state":
            return int(state_of(tuple(w.pose), tuple(w.goal), obstacles, self.config.detection_radius))
        x, y, a = w.pose
        near = np.zeros(3)
        if len(obstacles):
            d = np.hypot(obstacles[:, 0] - x, obstacles[:, 1] - y) - obstacles[:, 2]
            j = int(np.argmin(d))
            if d[j] < self.config.detection_radius:
                near = np.array([obstacles[j, 0] - x, obstacles[j, 1] - y, obstacles[j, 2]])
        vec = np.array([x, y, math.cos(a), math.sin(a), w.goal[0] - x, w.goal[1] - y, *near], dtype=np.float32)
        space = self.observation_space(self.possible_agents[0])
        return np.clip(vec, space.low, space.high).astype(np.float32)

    def _observation(self) -> dict[str, Any]:
        obs = self.world_observation()
        return {agent: obs.copy() if isinstance(obs, np.ndarray) else obs for agent in self.agents}

    def reset(self, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        if seed is not None:
            self.np_random, self.np_random_seed = seeding.np_random(seed)
            self.world.seed_rounds(seed)
        self.world.reset()
        self.agents = list(self.possible_agents)
        self._frames = [tuple(self.world.pose)]
        return self._observation(), {a: {} for a in self.agents}

    def step(self, actions: dict[str, int]) -> tuple[dict, dict, dict, dict, dict]:
        if not self.agents:
            raise RuntimeError("step() after the round ended: call reset()")
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise ValueError(f"actions: none given for {missing}")
        result = self.world.step([int(actions[a]) for a in self.possible_agents])
        self._frames.append(tuple(self.world.pose))
        agents = list(self.agents)
        obs = self._observation()
        rewards = {a: float(result.reward) for a in agents}
        terms = {a: bool(result.reached) for a in agents}
        truncs = {a: bool(result.truncated) for a in agents}
        infos = {a: {"r_distance": result.r_distance, "r_rotation": result.r_rotation,
                     "r_obstacle": result.r_obstacle, "moved": result.moved} for a in agents}
        if result.done:
            self.agents = []
        return obs, rewards, terms, truncs, infos

    def render(self) -> np.ndarray | None:
        """The round so far, top-down (`world.drawing`), as an RGB array."""
        if self.render_mode is None:
            return None
        from protocol.models import Obstacle, Point, Pose, StepEvent, WorldEvent
        from world.drawing import RoundRecord, draw_frame

        w, cfg = self.world, self.config
        start = self._frames[0]
        world = WorldEvent(round=w.round_index, step=0, world_version=0, width=cfg.width, height=cfg.height,
                           box_length=cfg.box_length, box_width=cfg.box_width, detection_radius=cfg.detection_radius,
                           box=Pose(x=start[0], y=start[1], theta=start[2]), goal=Point(x=w.goal[0], y=w.goal[1]),
                           goal_tolerance=cfg.goal_tolerance,
                           obstacles=tuple(Obstacle(x=float(o[0]), y=float(o[1]), radius=float(o[2]))
                                           for o in w.obstacles[w.active]))
        steps = tuple(StepEvent(round=w.round_index, step=i, actions=(), reward=0.0, r_distance=0.0, r_rotation=0.0,
                                r_obstacle=0.0, box=Pose(x=p[0], y=p[1], theta=p[2]), goal=world.goal, moved=True,
                                reached=False, done=False) for i, p in enumerate(self._frames[1:]))
        bgr = draw_frame(RoundRecord(w.round_index, world, (world,), steps), len(steps))
        return bgr[:, :, ::-1].copy()

    def close(self) -> None:
        pass


def parallel_env(**kwargs: Any) -> BoxPushingEnv:
    """PettingZoo's conventional constructor."""
    return BoxPushingEnv(**kwargs)
