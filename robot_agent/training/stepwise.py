"""A round driven one step at a time through the per-robot `Learner` objects and the
`World` API: the path a distributed robot agent takes. The compiled trainer must give
the same actions, poses and rewards (tests/test_trainer.py)."""

from __future__ import annotations

import numpy as np

from env_service.world import World
from robot_agent.learners import Learner
from robot_agent.perception import state_code

__all__ = ["run_round_stepwise"]


def run_round_stepwise(world: World, learners: list[Learner], goal_moves: np.ndarray | None = None
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Play one round; returns (actions per step, rewards, poses before each step + final).

    ``goal_moves`` rows (step, x, y) move the goal before that step (Fig 3.11)."""
    moves = {int(m[0]): (float(m[1]), float(m[2])) for m in (goal_moves if goal_moves is not None else ())}
    world.reset()
    radius = world.config.detection_radius
    for lr in learners:
        lr.start_round()
    s = int(state_code(world.pose, world.goal, world.obstacles, world.active, radius))
    actions_log, rewards, poses = [], [], [world.pose.copy()]
    while True:
        if world.steps in moves:
            world.move_goal(*moves[world.steps])
        chosen: list[int] = []
        for lr in learners:
            chosen.append(lr.select(s, tuple(chosen) if lr.sequential else ()))
        result = world.step(chosen)
        s2 = int(state_code(world.pose, world.goal, world.obstacles, world.active, radius))
        for lr in learners:
            lr.learn(s, chosen, result.reward, s2, result.reached)
        actions_log.append(chosen)
        rewards.append(result.reward)
        poses.append(world.pose.copy())
        s = s2
        if result.done:
            break
    return np.array(actions_log), np.array(rewards), np.array(poses)
