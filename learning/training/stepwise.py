"""A round driven one step at a time through the per-robot `Learner` objects and the
`World` API: the path a distributed robot agent takes. The compiled trainer must give
the same actions, poses and rewards (tests/unit/test_trainer.py)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from world.kinematic import World
from learning.learners import Learner
from world.perception import state_code
from learning.planning.arbitrator import PLANNING, PlanArbitrator
from learning.planning.box_planner import BoxPlanner

__all__ = ["run_round_stepwise", "play_round", "RoundPlay"]


@dataclass(frozen=True)
class RoundPlay:
    actions: np.ndarray  # (steps, n)
    rewards: np.ndarray
    poses: np.ndarray  # before each step, and the final pose
    moved: np.ndarray  # per step: did the box move (not blocked)
    reached: bool


def play_round(world: World, learners: list[Learner], goal_moves: np.ndarray | None = None,
               arbitrator: PlanArbitrator | None = None, planner: BoxPlanner | None = None) -> RoundPlay:
    """Play one round; ``goal_moves`` rows (step, x, y) move the goal before that step (Fig 3.11).
    With an ``arbitrator`` and the leader's ``planner`` (§2.5), trapped steps take the plan."""
    moves = {int(m[0]): (float(m[1]), float(m[2])) for m in (goal_moves if goal_moves is not None else ())}
    world.reset()
    radius = world.config.detection_radius
    for lr in learners:
        lr.start_round()
    if arbitrator is not None:
        arbitrator.start_round()
    if planner is not None:
        planner.start_round()
    s = int(state_code(world.pose, world.goal, world.obstacles, world.active, radius))
    actions_log, rewards, poses, moved = [], [], [world.pose.copy()], []
    reached = False
    while True:
        if world.steps in moves:
            world.move_goal(*moves[world.steps])
        plan = None
        if arbitrator is not None and planner is not None and arbitrator.mode == PLANNING:
            plan = planner.suggest(world.pose, world.goal, world.obstacles[world.active])
        chosen: list[int] = list(plan) if plan is not None else []
        for lr in learners if plan is None else ():
            chosen.append(lr.select(s, tuple(chosen) if lr.sequential else ()))
        result = world.step(chosen)
        if arbitrator is not None:
            arbitrator.observe(world.pose, world.goal)
        s2 = int(state_code(world.pose, world.goal, world.obstacles, world.active, radius))
        for lr in learners:
            lr.learn(s, chosen, result.reward, s2, result.reached)
        actions_log.append(chosen)
        rewards.append(result.reward)
        poses.append(world.pose.copy())
        moved.append(result.moved)
        s = s2
        if result.done:
            reached = result.reached
            break
    return RoundPlay(np.array(actions_log), np.array(rewards), np.array(poses), np.array(moved), reached)


def run_round_stepwise(world: World, learners: list[Learner], goal_moves: np.ndarray | None = None,
                       arbitrator: PlanArbitrator | None = None, planner: BoxPlanner | None = None
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Play one round; returns (actions per step, rewards, poses before each step + final)."""
    play = play_round(world, learners, goal_moves, arbitrator, planner)
    return play.actions, play.rewards, play.poses
