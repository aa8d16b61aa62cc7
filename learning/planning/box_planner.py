"""The leader robot's local planning for the box (thesis §2.4.2, §2.5): the fused obstacles
around the box become a bounded local environment (Fig 2.4), and the leader plans the
team's pushes in it.

Two methods. ``"potential"`` is §2.4.2 read as one step of descent: the box as a point,
obstacles grown by ``inflate``, and the joint push whose predicted motion best follows
−∇φ of the navigation function. It escapes open traps (Fig 2.3), but where the way
out is a gap the 120 × 80 box can pass only turned, the point model leads it in and the
greedy push stalls: in trained SQKF rounds it held the rights for 4,600–4,900 of 5,000
steps in every round that hit the cap. ``"search"`` (the default) plans a path over box
poses instead (`escape.escape_search`: the exact footprint, the sensed obstacles, best
first towards a pose ``escape`` nearer the goal), commits to it, and searches again when
the box is not where the path said; where no path is found it falls back to the
potential step.

Two of §2.5's open points are readings here. What the search plans around: the obstacles
sensed now (``obstacles="sensed"``, the literal "local environment"), or every one sensed
this round (``"remembered"``). With the sensed ones alone the guide changes as obstacles
come into and drop out of range, and in a trap met in training (round 223 of seed 0's
evaluation layouts) the planner pushed the box back and forth between two such views for
4,500 steps; remembering them it left in 262. And what counts as escaped: a pose ``escape``
nearer the goal in a straight line (``target="straight"``), or by the guide's path
(``"path"``), so a dead end along a wall is no way out.

Candidates are joint actions of distinct pushes (two robots cannot share a contact point).
The leader predicts each push with the env's kinematic box model (world.dynamics,
eq 3.12–3.14): composed in-process, as the planning robot of the thesis knew that model.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Sequence

import numpy as np

from world.config import WorldConfig
from world.dynamics import box_response, net_push, pose_is_free
from world.kernel import pack_params, step_box, step_out
from world.kinematic import scaled_contacts
from protocol.actions import DIRECTIONS, N_ACTIONS
from learning.planning.escape import escape_search, wavefront
from learning.planning.navigation import LocalEnvironment, clearance, gradient

if TYPE_CHECKING:
    from learning.learners.config import LearnerConfig

__all__ = ["BoxPlanner", "local_environment", "planner_for"]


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


def _within(obs: np.ndarray, box: Sequence[float], radius: float) -> np.ndarray:
    """Which (x, y, r) obstacles reach into the disc of ``radius`` about the box."""
    return np.hypot(obs[:, 0] - box[0], obs[:, 1] - box[1]) < radius + obs[:, 2]


@dataclass
class BoxPlanner:
    config: WorldConfig
    radius: float = 260.0
    inflate: float = 45.0
    method: str = "search"
    escape: float = 60.0  # the search aims this much nearer the goal (the arbitrator hands back at 20)
    weight: float = 2.0
    max_nodes: int = 10_000
    clearance: float = 15.0  # the search's guide keeps the box this far off obstacles where it can
    target: str = "straight"  # escape nearer by the straight line, or by the guide's path ("path")
    obstacles: str = "sensed"  # plan around those sensed now, or every one sensed this round ("remembered")

    def __post_init__(self) -> None:
        cfg = self.config
        if self.method not in ("search", "potential"):
            raise ValueError(f"method: 'search' or 'potential', not {self.method!r}")
        if self.target not in ("straight", "path"):
            raise ValueError(f"target: 'straight' or 'path', not {self.target!r}")
        if self.obstacles not in ("sensed", "remembered"):
            raise ValueError(f"obstacles: 'sensed' or 'remembered', not {self.obstacles!r}")
        self.contacts = scaled_contacts(cfg)
        self.directions = np.ascontiguousarray(DIRECTIONS)
        self.forces = np.asarray(cfg.robot_forces(), dtype=np.float64)
        n = cfg.n_robots
        if n > N_ACTIONS:
            raise ValueError(f"n_robots: at most {N_ACTIONS} robots can push at distinct contact points")
        self.candidates = [np.array(c, dtype=np.int64) for c in itertools.permutations(range(N_ACTIONS), n)]
        distinct: dict[tuple[float, float, float], np.ndarray] = {}
        for joint in self.candidates:  # pushes with one net force and torque are one move of the box
            fx, fy, tq = net_push(joint, self.forces, self.contacts, self.directions)
            distinct.setdefault((round(fx, 9), round(fy, 9), round(tq, 9)), joint)
        self.moves = np.array(list(distinct.values()), dtype=np.int64).reshape(-1, n)
        self.params = pack_params(cfg)
        self.reach = cfg.c_f * max(math.hypot(*net_push(m, self.forces, self.contacts, self.directions)[:2])
                                   for m in self.moves)
        self._path: list[tuple[np.ndarray, tuple[int, ...]]] = []  # (pose it starts from, joint push)
        self._fields: dict[tuple[bytes, float], np.ndarray] = {}  # wavefronts by goal, obstacles and growth
        self._failed: set[bytes] = set()  # where a search found nothing this round: not searched again
        self._known = np.zeros((0, 3))  # obstacles="remembered": every obstacle sensed this round

    def start_round(self) -> None:
        """A new layout: no committed path, and earlier failures say nothing about it."""
        self._path, self._fields, self._failed, self._known = [], {}, set(), np.zeros((0, 3))

    def direction(self, box: Sequence[float], goal: Sequence[float], obstacles: np.ndarray) -> np.ndarray:
        """Unit −∇φ at the box centre (towards the local goal where φ is flat)."""
        env = local_environment(box, goal, obstacles, self.radius, self.inflate)
        q = (float(box[0]), float(box[1]))
        g = -gradient(env, q) if env.free(q) else np.zeros(2)
        if np.linalg.norm(g) < 1e-12:
            g = np.asarray(env.goal) - np.asarray(q)
        return g / max(np.linalg.norm(g), 1e-12)

    def plan(self, box: Sequence[float], goal: Sequence[float], obstacles: np.ndarray) -> tuple[int, ...]:
        """The team's joint push for the box at ``box``: the next of the committed path, else
        a new search's first (``method="search"``), else the potential step."""
        if self.method == "search":
            here = np.asarray(box, dtype=np.float64)
            # where the path said: np.allclose(…, rtol=0, atol=1e-6), without its 100 µs of checks a step
            if self._path and float(np.abs(self._path[0][0] - here).max()) <= 1e-6:
                return self._path.pop(0)[1]
            self._path = self._search(here, np.asarray(goal, dtype=np.float64), obstacles)
            if self._path:
                return self._path.pop(0)[1]
        return self.potential_step(box, goal, obstacles)

    def _search(self, box: np.ndarray, goal: np.ndarray, obstacles: np.ndarray) -> list[tuple[np.ndarray, tuple[int, ...]]]:
        """A path of (pose, joint push) towards a pose ``escape`` nearer the goal, over the obstacles the
        team senses (those reaching into the local disc); [] when none is found. Guided first with a
        turning margin, then by the half-width alone; a spot where both found nothing is remembered
        for the round, so a trap costs one failed search, not one per planned step."""
        near = self.obstacles_around(box, obstacles)
        spot = goal.tobytes() + near.tobytes() + np.floor(box[:2] / 10.0).tobytes()
        if spot in self._failed:
            return []
        cfg = self.config
        half = min(cfg.box_length, cfg.box_width) / 2
        ix, iy = int(box[0] / 10.0), int(box[1] / 10.0)
        for grow in (half + self.clearance, half):
            field = self._guide(goal, near, grow)
            around = field[max(iy - 3, 0): iy + 4, max(ix - 3, 0): ix + 4]  # the box's own square may be grown over
            if grow != half and not np.isfinite(around).any():
                continue  # the margin closes every way from here
            path = self._search_guided(box, goal, near, field, around)
            if path:
                return path
        self._failed.add(spot)
        return []

    def obstacles_around(self, box: np.ndarray, obstacles: np.ndarray) -> np.ndarray:
        """What the leader plans around from ``box``: the obstacles reaching into the local disc (those
        the team senses), and with ``obstacles="remembered"`` those sensed earlier this round that are
        out of sight from here (one in sight is sensed afresh, so one moved or gone is forgotten)."""
        obs = np.asarray(obstacles, dtype=np.float64).reshape(-1, 3)
        near = obs[_within(obs, box, self.radius)]
        if self.obstacles == "remembered":
            near = self._known = np.concatenate((self._known[~_within(self._known, box, self.radius)], near))
        return np.ascontiguousarray(near)

    def _search_guided(self, box: np.ndarray, goal: np.ndarray, near: np.ndarray, field: np.ndarray,
                       around: np.ndarray) -> list[tuple[np.ndarray, tuple[int, ...]]]:
        """The search towards ``escape`` nearer the goal: in a straight line, or (``target="path"``) by the
        guide's path from the nearest open square ``around`` the box (at the goal itself either way)."""
        active = np.ones(len(near), dtype=np.bool_)
        tolerance = self.config.goal_tolerance
        if self.target == "path" and np.isfinite(around).any():
            target, by_path = tolerance, max(float(around.min()) - self.escape, 0.0)
        else:  # (walled in by the guide: no path distance to measure by)
            target, by_path = max(math.hypot(goal[0] - box[0], goal[1] - box[1]) - self.escape, tolerance), -1.0
        steps = np.empty(self.max_nodes, dtype=np.int64)
        n = escape_search(box.copy(), goal, target, near, active, self.moves, self.forces, self.contacts,
                          self.directions, self.params, self.reach, self.weight, 3.0, math.radians(5.0),
                          self.max_nodes, field, 10.0, steps, by_path)
        path, p, out = [], box.copy(), step_out()
        for m in steps[: max(n, 0)]:
            joint = self.moves[m]
            path.append((p.copy(), tuple(int(a) for a in joint)))
            step_box(p, near, active, goal, joint, self.forces, self.contacts, self.directions, self.params, out)
        return path

    def _guide(self, goal: np.ndarray, near: np.ndarray, grow: float) -> np.ndarray:
        """The search's navigation function: the wavefront with obstacles grown by ``grow``."""
        key = (goal.tobytes() + near.tobytes(), grow)
        if key not in self._fields:
            if len(self._fields) > 64:
                self._fields.clear()
            cfg = self.config
            self._fields[key] = wavefront(goal, near, grow, cfg.width, cfg.height, 10.0)
        return self._fields[key]

    def potential_step(self, box: Sequence[float], goal: Sequence[float], obstacles: np.ndarray) -> tuple[int, ...]:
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

    def suggest(self, box: Sequence[float], goal: Sequence[float],
                obstacles: np.ndarray | Sequence[tuple[float, float, float]]) -> tuple[int, ...] | None:
        """`plan`, or None where the planner has nothing to offer (a closed local environment,
        every push blocked): the learners then decide that step. ``obstacles``: (x, y, r) rows."""
        try:
            return self.plan(box, goal, np.asarray(obstacles, dtype=np.float64).reshape(-1, 3))
        except ValueError:
            return None


def planner_for(world: WorldConfig, config: "LearnerConfig") -> BoxPlanner:
    """The leader's planner in ``world`` with a learner configuration's §2.5 parameters (``plan_*``)."""
    return BoxPlanner(world, radius=config.plan_radius, clearance=config.plan_clearance, target=config.plan_target,
                      obstacles=config.plan_obstacles)
