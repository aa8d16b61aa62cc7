"""The leader robot's local planning for the box (thesis §2.4.2, §2.5): the fused obstacles
around the box become a bounded local environment (Fig 2.4) for the navigation function,
and the joint push whose predicted box motion best follows −∇φ is chosen for the team.

The box is planned as a point: obstacles are grown by ``inflate`` (a C-space margin),
and every candidate push is checked with the exact box footprint before it is taken.
Candidates are joint actions of distinct pushes (two robots cannot share a contact point).
The leader predicts each push with the env's kinematic box model (env_service.dynamics,
eq 3.12–3.14): composed in-process, as the planning robot of the thesis knew that model.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from env_service.config import WorldConfig
from env_service.dynamics import box_response, net_push, pose_is_free
from env_service.world import scaled_contacts
from protocol.actions import DIRECTIONS, N_ACTIONS
from robot_agent.planning.navigation import LocalEnvironment, clearance, gradient

__all__ = ["BoxPlanner", "local_environment"]


def local_environment(box: Sequence[float], goal: Sequence[float], obstacles: np.ndarray, radius: float,
                      inflate: float, k: float = 10.0) -> LocalEnvironment:
    """A disc of ``radius`` about the box with the obstacles that reach into it, grown by
    ``inflate``; the local goal is the goal if it lies well inside, else the free point
    of an inner circle nearest the goal's bearing."""
    bx, by = float(box[0]), float(box[1])
    obs = tuple((float(o[0]), float(o[1]), float(o[2]) + inflate) for o in obstacles
                if math.hypot(o[0] - bx, o[1] - by) < radius + o[2] + inflate)
    def room(q: tuple[float, float]) -> float:
        return clearance((bx, by), radius, obs, q)

    margin = 0.1 * radius
    gx, gy = float(goal[0]), float(goal[1])
    if math.hypot(gx - bx, gy - by) < radius - 2 * margin and room((gx, gy)) > margin:
        local = (gx, gy)
    else:
        bearing = math.atan2(gy - by, gx - bx)
        ring = radius - 2 * margin
        local = None
        for step in range(0, 181, 5):  # nearest free bearing, alternating sides
            for sign in (1, -1):
                a = bearing + sign * math.radians(step)
                q = (bx + ring * math.cos(a), by + ring * math.sin(a))
                if room(q) > margin:
                    local = q
                    break
            if local is not None:
                break
        if local is None:
            raise ValueError("no free local goal around the box: the local environment is closed")
    return LocalEnvironment((bx, by), radius, obs, local, k=k)


@dataclass
class BoxPlanner:
    config: WorldConfig
    radius: float = 260.0
    inflate: float = 45.0

    def __post_init__(self) -> None:
        cfg = self.config
        self.contacts = scaled_contacts(cfg)
        self.directions = np.ascontiguousarray(DIRECTIONS)
        self.forces = np.asarray(cfg.robot_forces(), dtype=np.float64)
        n = cfg.n_robots
        if n > N_ACTIONS:
            raise ValueError(f"n_robots: at most {N_ACTIONS} robots can push at distinct contact points")
        self.candidates = [np.array(c, dtype=np.int64) for c in itertools.permutations(range(N_ACTIONS), n)]

    def direction(self, box: Sequence[float], goal: Sequence[float], obstacles: np.ndarray) -> np.ndarray:
        """Unit −∇φ at the box centre (towards the local goal where φ is flat)."""
        env = local_environment(box, goal, obstacles, self.radius, self.inflate)
        q = (float(box[0]), float(box[1]))
        g = -gradient(env, q) if env.free(q) else np.zeros(2)
        if np.linalg.norm(g) < 1e-12:
            g = np.asarray(env.goal) - np.asarray(q)
        return g / max(np.linalg.norm(g), 1e-12)

    def plan(self, box: Sequence[float], goal: Sequence[float], obstacles: np.ndarray) -> tuple[int, ...]:
        """The joint push whose predicted move (eq 3.12–3.14) goes furthest along −∇φ, free of obstacles."""
        cfg = self.config
        d = self.direction(box, goal, obstacles)
        x, y, a = float(box[0]), float(box[1]), float(box[2])
        active = np.ones(len(obstacles), dtype=np.bool_)
        best, best_score = None, -math.inf
        for joint in self.candidates:
            fx, fy, torque = net_push(joint, self.forces, self.contacts, self.directions)
            nx, ny, na, _, _ = box_response(x, y, a, fx, fy, torque, cfg.c_f, cfg.c_t)
            if not pose_is_free(nx, ny, na, cfg.box_length / 2, cfg.box_width / 2, cfg.width, cfg.height,
                                obstacles, active):
                continue
            score = (nx - x) * d[0] + (ny - y) * d[1] - 5.0 * abs(na - a)  # progress, little turning
            if score > best_score:
                best, best_score = joint, score
        if best is None:
            raise ValueError("every joint push is blocked: the box cannot move")
        return tuple(int(k) for k in best)
