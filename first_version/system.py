"""The first-version system in one loop (thesis §3.3.3): a 400×400 world, a 60×40 box, the
learning/evolution agent choosing each step's cooperation strategy (Q-learning and the GA,
arbitrated 0.7 / 0.3, Fig 3.8) or sweeping, the box moved by the kinematic response of
eq 3.12–3.14 (world.dynamics, composed in-process), and the goal that may move
mid-run (Fig 3.11: from (380, 370) to (385, 60)).

Sweeping: a mobile robot leaves the box, pushes the blocking removable obstacle out of
the path and returns while the others hold (Fig 3.12); the box stays put that step. A
team may mix fixed-base arms (§2.7.1), which push only inside their workspace and never
sweep, with mobile robots."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
import numpy as np

from world.dynamics import box_response, pose_is_free
from robot_model.behaviours.search import Wander
from robot_model.control.kinematics import integrate
from first_version.fitness import FitnessWeights, fitness, removable_in_path
from first_version.ga import GeneticAlgorithm, Individual
from first_version.learning import EvolutionArbitrator, StrategyQ, progress_reward
from first_version.strategy import SWEEP, Push, Strategy, net_wrench, state_code

__all__ = ["FirstVersionWorld", "LearningEvolutionAgent", "run"]


@dataclass
class FirstVersionWorld:
    box: tuple[float, float, float] = (60.0, 60.0, 0.0)
    goal: tuple[float, float] = (380.0, 370.0)
    obstacles: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    removable: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    size: tuple[float, float] = (400.0, 400.0)
    half: tuple[float, float] = (30.0, 20.0)
    c_f: float = 0.2
    c_t: float = 0.02
    tolerance: float = 30.0  # (385, 60) lies 15 from the wall, closer than a 60×40 box's centre can come
    swept: int = 0
    team: tuple[str, ...] = ("mobile", "mobile", "mobile")  # "arm" or "mobile" per robot (Fig 3.12)
    arm_base: tuple[float, float] = (0.0, 0.0)  # where a fixed-base arm stands
    arm_links: tuple[float, float] = (220.0, 180.0)  # its two links, world units
    sweepers: list[int] = field(default_factory=list)  # which robot left the box to sweep, each time

    @property
    def distance(self) -> float:
        return math.hypot(self.goal[0] - self.box[0], self.goal[1] - self.box[1])

    def sweep_needed(self) -> bool:
        """A removable obstacle in the path, and a mobile robot to sweep it (an arm cannot leave its base)."""
        return "mobile" in self.team and removable_in_path(self.box, self.goal, self.obstacles, self.removable,
                                                           reach=120.0, clearance=self.half[1])

    def reaches(self, point: tuple[float, float]) -> bool:
        """Whether the arm's end effector can get to ``point`` (its annular workspace)."""
        d = math.dist(point, self.arm_base)
        return abs(self.arm_links[0] - self.arm_links[1]) <= d <= sum(self.arm_links)

    def feasible(self, action: Strategy) -> Strategy:
        """The strategy as the team can carry it out: an arm's push out of its reach has no force."""
        _, _, points = net_wrench(action, self.box, *self.half)
        return tuple(p if kind != "arm" or self.reaches(pt) else Push(p.alpha, p.beta, 0.0)
                     for p, kind, pt in zip(action, self.team, points))

    def apply(self, action: Individual) -> bool:
        """Carry out one step; True if the box moved (a blocked push is not made, §3.4.3)."""
        if action == SWEEP:
            mobiles = [i for i, kind in enumerate(self.team) if kind == "mobile"]
            if not mobiles:
                return False  # nobody can leave the box: nothing happens
            keep = [not (rem and removable_in_path(self.box, self.goal, o[None, :], np.array([True]), 120.0,
                                                   self.half[1])) for o, rem in zip(self.obstacles, self.removable)]
            if not all(keep):  # a mobile robot sweeps (this world does not track where each robot stands,
                self.sweepers.append(mobiles[0])  # so the first goes); the others, the arm too, hold the box
            self.swept += len(keep) - sum(keep)
            self.obstacles, self.removable = self.obstacles[keep], self.removable[keep]
            return False
        assert not isinstance(action, str)
        force, torque, _ = net_wrench(self.feasible(action), self.box, *self.half)
        c, s = math.cos(self.box[2]), math.sin(self.box[2])
        fx, fy = c * force[0] + s * force[1], -s * force[0] + c * force[1]  # back to the box frame
        nx, ny, na, _, _ = box_response(*self.box, fx, fy, torque, self.c_f, self.c_t)
        if not pose_is_free(nx, ny, na, self.half[0], self.half[1], self.size[0], self.size[1], self.obstacles,
                            np.ones(len(self.obstacles), dtype=np.bool_)):
            return False
        self.box = (nx, ny, na)
        return True


@dataclass
class LearningEvolutionAgent:
    """The learning/evolution agent of Fig 3.3: decides the whole team's strategy each step."""

    n_robots: int = 3
    rng: np.random.Generator = field(default_factory=lambda: np.random.default_rng(0))
    weights: FitnessWeights = field(default_factory=FitnessWeights)
    generations: int = 15
    radius: float = 80.0
    catalogue_size: int = 24

    def __post_init__(self) -> None:
        self.ga = GeneticAlgorithm(self.n_robots)
        catalogue: list[Individual] = [SWEEP] + [self.ga.random_strategy(self.rng) for _ in range(self.catalogue_size)]
        self.q = StrategyQ(catalogue)
        self.arbitrator = EvolutionArbitrator()

    def state(self, world: FirstVersionWorld) -> tuple[int, int]:
        return state_code(world.box, world.goal, world.obstacles, self.radius)

    def decide(self, world: FirstVersionWorld) -> tuple[Individual, int | None]:
        """(the strategy, its catalogue index if the learner chose it)."""
        s = self.state(world)
        index = self.q.select(s, self.rng)
        learned = self.q.catalogue[index]
        needed = world.sweep_needed()
        evolved, _ = self.ga.run(lambda c: fitness(c, world.box, world.goal, world.obstacles, needed, *world.half,
                                                   self.weights), self.rng, self.generations, seed_individuals=[learned])
        choice = self.arbitrator.choose(learned, evolved, self.rng)
        return choice, self.q.index(choice)  # a GA find becomes an action the learner can value

    def learn(self, s: tuple[int, int], index: int, d_before: float, world: FirstVersionWorld) -> None:
        self.q.learn(s, index, progress_reward(d_before, world.distance), self.state(world))


def run(world: FirstVersionWorld, agent: LearningEvolutionAgent, max_steps: int = 400,
        goal_switch: tuple[int, tuple[float, float]] | None = None) -> dict[str, object]:
    """Push until the goal is reached or ``max_steps``; ``goal_switch`` = (step, new goal)."""
    trace: list[tuple[float, float]] = [world.box[:2]]
    sweeps = 0
    for step in range(max_steps):
        if goal_switch is not None and step == goal_switch[0]:
            world.goal = goal_switch[1]
        s, d = agent.state(world), world.distance
        action, index = agent.decide(world)
        sweeps += action == SWEEP
        world.apply(action)
        if index is not None:
            agent.learn(s, index, d, world)
        trace.append(world.box[:2])
        if world.distance <= world.tolerance and (goal_switch is None or step >= goal_switch[0]):
            return {"reached": True, "steps": step + 1, "trace": trace, "sweeps": sweeps}
    return {"reached": False, "steps": max_steps, "trace": trace, "sweeps": sweeps}



def search_box(world: FirstVersionWorld, n_robots: int, rng: np.random.Generator, *, sight: float = 60.0,
               speed: float = 4.0, turn: float = 0.04, radius: float = 8.0, max_ticks: int = 20_000
               ) -> tuple[int | None, int, list[tuple[float, float, float]]]:
    """§3.3.3: the robots start scattered and wander (straight on, a new random heading on
    reaching a wall or another robot) until one sees the box; it broadcasts the box's
    position and becomes the leader. Returns (leader, ticks, the robots' poses)."""
    w, h = world.size
    poses: list[tuple[float, float, float]] = []
    while len(poses) < n_robots:
        p = (float(rng.uniform(radius, w - radius)), float(rng.uniform(radius, h - radius)),
             float(rng.uniform(-math.pi, math.pi)))
        if math.dist(p[:2], world.box[:2]) > sight + 40 and all(math.dist(p[:2], q[:2]) > 3 * radius for q in poses):
            poses.append(p)
    walkers = [Wander(rng, speed, turn) for _ in range(n_robots)]
    for tick in range(max_ticks):
        for i in range(n_robots):
            x, y, th = poses[i]
            ahead = (x + 2 * radius * math.cos(th), y + 2 * radius * math.sin(th))
            bumped = not (radius <= ahead[0] <= w - radius and radius <= ahead[1] <= h - radius) or any(
                j != i and math.dist(ahead, poses[j][:2]) < 2 * radius for j in range(n_robots))
            v, om = walkers[i].command(th, bumped)
            poses[i] = integrate(poses[i], v if not bumped or v == 0 else 0.0, om, 1.0)
        seen = [i for i in range(n_robots) if math.dist(poses[i][:2], world.box[:2]) < sight]
        if seen:
            return seen[0], tick + 1, poses
    return None, max_ticks, poses
