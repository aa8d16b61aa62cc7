"""The in-process trainer: a `World` and a team of learners driven by the compiled
round loop, with round results, traces and checkpoints."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from world.config import WorldConfig
from world.kinematic import World
from learning.learners import LearnerConfig
from world.perception import state_code
from learning.planning.arbitration import arbitration_reset
from learning.planning.arbitrator import arbitrator_for
from learning.training.kernel import DONE, NEED_PLAN, RS_FIELDS, run_round
from learning.training.learner_team import LearnerTeam
from learning.training.team_state import TeamState

__all__ = ["Trainer", "StepwiseTrainer", "make_trainer", "RoundResult", "RoundTrace"]

_RS = {name: i for i, name in enumerate(RS_FIELDS)}  # the compiled loop's round state, by field


@dataclass(frozen=True)
class RoundTrace:
    """Per-step record of one round, for plots and equivalence checks."""

    rewards: np.ndarray
    terms: np.ndarray
    poses: np.ndarray
    actions: np.ndarray
    states: np.ndarray
    goal: np.ndarray
    obstacles: np.ndarray


@dataclass(frozen=True)
class RoundResult:
    round: int
    steps: int
    reached: bool
    reward_sum: float
    blocked: int
    trace: RoundTrace | None = field(default=None, repr=False)
    planned: int = 0  # steps whose joint push the leader's planner chose (§2.5)

    @property
    def average_reward(self) -> float:
        """Average global reward per round (§4.3): sum of rewards / number of steps."""
        return self.reward_sum / self.steps if self.steps else 0.0


class Trainer:
    """Runs rounds of a team in a world; learner state carries over between rounds."""

    def __init__(self, world: WorldConfig, learner: LearnerConfig, seed: int, world_seed: int | None = None) -> None:
        if learner.n_robots != world.n_robots:
            raise ValueError(f"n_robots: learner has {learner.n_robots}, world has {world.n_robots}")
        self.world = World(world, seed=seed if world_seed is None else world_seed)
        self.team = self._team(learner, seed)
        self.rounds_trained = 0
        self.arbitration = arbitrator_for(learner).state  # the §2.5 switch's vector, used when arbitrate
        self.planner = None
        if learner.arbitrate:
            from learning.planning.box_planner import planner_for

            self.planner = planner_for(world, learner)
        self.forced = np.zeros(world.n_robots, dtype=np.int64)

    def _team(self, learner: LearnerConfig, seed: int) -> TeamState:
        return TeamState(learner, seed)

    def reseed_world(self, seed: int, first_round: int = 0) -> None:
        """Restart the round-layout sequence: the next round is round ``first_round`` of ``seed``."""
        self.world.seed_rounds(seed, first_round)

    def run_round(self, record: bool = False, goal_moves: np.ndarray | None = None) -> RoundResult:
        w = self.world
        w.reset()
        cfg = w.config
        n = cfg.n_robots
        max_steps = cfg.max_steps
        rs = np.zeros(len(RS_FIELDS))
        rs[_RS["state"]] = state_code(w.pose, w.goal, w.obstacles, w.active, cfg.detection_radius)
        rs[_RS["max_steps"]] = max_steps
        if record:
            tr = (np.zeros(max_steps), np.zeros((max_steps, 3)), np.zeros((max_steps + 1, 3)),
                  np.zeros((max_steps, n), dtype=np.int64), np.zeros(max_steps, dtype=np.int64))
        else:
            tr = (np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, n), dtype=np.int64),
                  np.zeros(0, dtype=np.int64))
        moves = np.zeros((0, 3)) if goal_moves is None else np.asarray(goal_moves, dtype=np.float64).reshape(-1, 3)
        t = self.team
        if t.config.kind == "sqkf" and t.config.sqkf_tau_per_round:
            t.taus[:] = t.config.sqkf_tau0
        arbitration_reset(self.arbitration)
        if self.planner is not None:
            self.planner.start_round()
        while True:
            status = run_round(t.kind, w.pose, w.obstacles, w.active, w.removable, w.goal, w.forces, w.contacts,
                               w.directions, w.params, w.rng_state, w.bias, moves, t.tables, t.offsets, t.visits, t.rngs,
                               t.taus, t.lp, t.kf, t.efs, t.eis, t.forms, self.arbitration, self.forced, rs, *tr)
            if status == DONE:
                break
            if status == NEED_PLAN:
                plan = self.planner.suggest(w.pose, w.goal, w.obstacles[w.active])
                if plan is not None:
                    self.forced[:] = plan
                rs[_RS["plan"]] = 1 if plan is not None else -1
            else:
                t.grow_filter()
        steps = int(rs[_RS["step"]])
        w.steps = steps
        trace = None
        if record:
            trace = RoundTrace(tr[0][:steps].copy(), tr[1][:steps].copy(), tr[2][: steps + 1].copy(),
                               tr[3][:steps].copy(), tr[4][:steps].copy(), w.goal.copy(), w.obstacles.copy())
        return RoundResult(w.round_index, steps, bool(rs[_RS["reached"]]), float(rs[_RS["reward_sum"]]),
                           int(rs[_RS["moves_blocked"]]), trace, int(rs[_RS["planned"]]))


class StepwiseTrainer(Trainer):
    """The `Trainer` interface for learners the compiled loop does not run: the team's
    `Learner` objects play through the `World` one step at a time (slower, same rounds)."""

    def _team(self, learner: LearnerConfig, seed: int) -> LearnerTeam:  # type: ignore[override]
        return LearnerTeam(learner, seed)

    def run_round(self, record: bool = False, goal_moves: np.ndarray | None = None) -> RoundResult:
        from learning.training.stepwise import play_round

        if record:
            raise ValueError("record: the stepwise trainer keeps no per-step trace (play_round returns one)")
        play = play_round(self.world, self.team.learners, goal_moves)
        return RoundResult(self.world.round_index, len(play.rewards), play.reached, float(play.rewards.sum()),
                           int((~play.moved).sum()))


def make_trainer(world: WorldConfig, learner: LearnerConfig, seed: int) -> Trainer:
    """The compiled trainer for the thesis's three learners, the stepwise one for the rest."""
    from learning.training.kernel import KIND_CODES

    return (Trainer if learner.kind in KIND_CODES else StepwiseTrainer)(world, learner, seed)
