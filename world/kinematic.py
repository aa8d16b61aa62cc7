"""The box-pushing world (docs/architecture.md §3): rounds, steps, dynamic obstacles, a movable goal.

`reset(seed)` / `step(actions)` are shaped so a PettingZoo ParallelEnv wrapper is thin;
all randomness flows from the seed given to `reset` (or to the constructor).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from world.config import WorldConfig
from world.kernel import (S_DISTANCE, S_MOVED, S_R_DISTANCE, S_R_OBSTACLE, S_R_ROTATION, S_REACHED, S_REWARD,
                          pack_params, step_out, world_step)
from world.scenario import Layout, generate_layout
from kernels.rng_state import new_state
from protocol.actions import CONTACTS, DIRECTIONS, N_ACTIONS

__all__ = ["World", "StepResult", "WorldSnapshot"]


@dataclass(frozen=True)
class WorldSnapshot:
    """The world at one moment: box pose, goal and the obstacles present, with the step and round."""

    box: np.ndarray
    goal: np.ndarray
    obstacles: np.ndarray  # (k, 3) active obstacles only
    step: int
    round: int


@dataclass(frozen=True)
class StepResult:
    """One step's outcome, with the three reward terms of eq 3.15-3.17 kept apart."""

    reward: float
    r_distance: float
    r_rotation: float
    r_obstacle: float
    moved: bool
    reached: bool
    truncated: bool
    distance: float
    obstacles_changed: int = 0

    @property
    def done(self) -> bool:
        return self.reached or self.truncated


def scaled_contacts(cfg: WorldConfig) -> np.ndarray:
    """The action table's contact points scaled to the configured box (table is for 120×80)."""
    return np.ascontiguousarray(CONTACTS * np.array([cfg.box_length / 120.0, cfg.box_width / 80.0]))


class World:
    """A round-based kinematic world; Q-tables live with the robots, never here."""

    step_is_quick = True  # a step takes microseconds: the env steps it where the last readiness lands

    def __init__(self, config: WorldConfig | None = None, seed: int | None = None) -> None:
        self.config = config or WorldConfig()
        self.params = pack_params(self.config)
        self.forces = np.asarray(self.config.robot_forces(), dtype=np.float64)
        self.contacts = scaled_contacts(self.config)
        self.directions = np.ascontiguousarray(DIRECTIONS)
        self._seq = np.random.SeedSequence(seed)
        self._round = -1
        self._out = step_out()
        self.layout: Layout | None = None

    # -- lifecycle -------------------------------------------------------------------
    def reset(self, seed: int | None = None) -> WorldSnapshot:
        """Start a new round with a new layout; ``seed`` restarts the round sequence."""
        if seed is not None:
            self.seed_rounds(seed)
        self._round += 1
        round_seq = np.random.SeedSequence(self._seq.entropy, spawn_key=(*self._seq.spawn_key, self._round))
        layout_seq, dyn_seq = round_seq.spawn(2)
        self.layout = generate_layout(self.config, np.random.default_rng(layout_seq))
        self.pose = self.layout.box.copy()
        self.goal = self.layout.goal.copy()
        self.obstacles = self.layout.obstacles.copy()
        self.removable = self.layout.removable.copy()
        self.active = np.ones(len(self.obstacles), dtype=np.bool_)
        self.rng_state = new_state(dyn_seq)
        self.bias = np.zeros(1)  # the drifting reward offset (WorldConfig.reward_bias), from 0 each round
        self.steps = 0
        fixed = self.config.fixed_layout
        if fixed is not None:  # the seeded draws above still happen, so round seeds stay aligned
            World.set_layout(self, fixed.box, fixed.goal, fixed.obstacles)
        return self.snapshot()

    def seed_rounds(self, seed: int | None, first_round: int = 0) -> None:
        """Restart the layout sequence: the next `reset()` draws round ``first_round`` of ``seed``."""
        self._seq = np.random.SeedSequence(seed)
        self._round = first_round - 1

    def snapshot(self) -> WorldSnapshot:
        return WorldSnapshot(self.pose.copy(), self.goal.copy(), self.obstacles[self.active].copy(),
                           self.steps, self._round)

    @property
    def round_index(self) -> int:
        return self._round

    # -- stepping --------------------------------------------------------------------
    def validate_actions(self, actions: Sequence[int], allow_absent: bool = False) -> np.ndarray:
        """Check a joint action before anything changes; the message names the robot.
        With ``allow_absent`` a slot may be −1: that robot is out of the team and pushes nothing."""
        if len(actions) != self.config.n_robots:
            raise ValueError(f"actions: expected {self.config.n_robots} actions, got {len(actions)}")
        low = -1 if allow_absent else 0
        checked = []
        for i, a in enumerate(actions):
            if isinstance(a, bool) or not isinstance(a, (int, np.integer)) or not low <= int(a) < N_ACTIONS:
                raise ValueError(f"actions[{i}]: {a!r} is not a push action 0..{N_ACTIONS - 1}"
                                 + (" or −1 (absent)" if allow_absent else ""))
            checked.append(int(a))
        return np.array(checked, dtype=np.int64)  # one call into numpy, not one per robot

    def step(self, actions: Sequence[int]) -> StepResult:
        """Apply one joint push (eq 3.12-3.14), score it (eq 3.15-3.18), maybe end the round.
        A slot of −1 is a robot that left the team: it pushes with no force."""
        if self.layout is None:
            raise RuntimeError("step() before reset()")
        arr = self.validate_actions(actions, allow_absent=True)
        forces = self.forces
        if -1 in actions:  # validated: a slot below 0 is −1 (asked of the actions, not of an array ufunc)
            absent = arr < 0
            forces = np.where(absent, 0.0, self.forces)
            arr = np.where(absent, 0, arr)
        return self._step(arr, forces)

    def _step(self, arr: np.ndarray, forces: np.ndarray) -> StepResult:
        out = self._out
        changed = world_step(self.pose, self.obstacles, self.active, self.removable, self.goal, arr, forces,
                             self.contacts, self.directions, self.params, self.bias, self.rng_state, out)
        self.steps += 1
        got = out.tolist()  # the outcome as Python floats in one call, not one numpy scalar per field
        reached = bool(got[S_REACHED])
        return StepResult(
            reward=got[S_REWARD], r_distance=got[S_R_DISTANCE],
            r_rotation=got[S_R_ROTATION], r_obstacle=got[S_R_OBSTACLE], moved=bool(got[S_MOVED]),
            reached=reached, truncated=(not reached) and self.steps >= self.config.max_steps,
            distance=got[S_DISTANCE],
            obstacles_changed=changed,
        )

    def set_layout(self, box: Sequence[float], goal: Sequence[float], obstacles: Sequence[Sequence[float]],
                   removable: Sequence[bool] | None = None) -> None:
        """Replace the current round's layout (a constructed scenario, e.g. the trap of Fig 2.3).
        Checked first: the box must be free of the obstacles and inside the world."""
        from world.dynamics import pose_is_free

        if self.layout is None:
            raise RuntimeError("set_layout() before reset()")
        obs = np.asarray(obstacles, dtype=np.float64).reshape(-1, 3)
        rem = np.zeros(len(obs), dtype=np.bool_) if removable is None else np.asarray(removable, dtype=np.bool_)
        if rem.shape != (len(obs),):
            raise ValueError(f"removable: {len(rem)} flags for {len(obs)} obstacles")
        cfg = self.config
        b = np.asarray(box, dtype=np.float64).reshape(3)
        if not pose_is_free(b[0], b[1], b[2], cfg.box_length / 2, cfg.box_width / 2, cfg.width, cfg.height, obs,
                            np.ones(len(obs), dtype=np.bool_)):
            raise ValueError(f"box {tuple(b)}: overlaps an obstacle or leaves the world")
        self.pose, self.goal = b.copy(), np.asarray(goal, dtype=np.float64).reshape(2).copy()
        self.obstacles, self.removable = obs.copy(), rem
        self.active = np.ones(len(obs), dtype=np.bool_)

    def move_goal(self, x: float, y: float) -> None:
        """Move the goal mid-round (thesis Fig 3.11); the round goes on towards the new goal."""
        if not (0.0 <= x <= self.config.width and 0.0 <= y <= self.config.height):
            raise ValueError(f"goal: ({x}, {y}) lies outside the {self.config.width}×{self.config.height} world")
        self.goal[:] = (x, y)
