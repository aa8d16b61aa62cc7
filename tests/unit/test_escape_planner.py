"""The leader's escape planner (thesis §2.4.2, §2.5): a numerical navigation function over
the local environment guides a search over box poses with the kinematic model (eq
3.12–3.14), so the team leaves traps that one step of potential descent cannot."""

from __future__ import annotations

import math

import numpy as np
import pytest

from world.config import WorldConfig
from world.kinematic import World
from learning.planning.box_planner import BoxPlanner
from learning.planning.escape import wavefront

# A trap met in SQKF training (round 241 of seed 0): the box wedged between three obstacles,
# in front of a gap the point model of the potential planner calls open.
WEDGED_BOX = (559.66, 365.64, -0.21)
WEDGED_GOAL = (176.93, 81.58)
WEDGED_OBSTACLES = [(436.0, 571.7, 23.6), (279.1, 589.8, 18.7), (315.9, 465.7, 24.5), (471.8, 399.4, 32.9),
                    (179.5, 177.6, 17.4), (207.6, 336.3, 32.5), (387.7, 211.4, 10.5), (527.4, 149.0, 26.8),
                    (520.0, 260.4, 20.2), (568.1, 290.8, 28.9), (666.0, 54.2, 16.7)]


def test_wavefront_in_free_space_is_the_8_connected_path_length():
    """With nothing in the way the guide is the octile distance to the goal's square."""
    field = wavefront(np.array([55.0, 55.0]), np.zeros((0, 3)), 0.0, 200.0, 100.0, 10.0)
    for iy, ix in [(5, 5), (5, 15), (9, 19), (0, 0)]:
        dx, dy = abs(ix - 5), abs(iy - 5)
        assert field[iy, ix] == pytest.approx(10.0 * (max(dx, dy) + (math.sqrt(2) - 1) * min(dx, dy)))


def test_wavefront_blocks_grown_obstacles_and_goes_round_them():
    """Squares within r + grow of an obstacle are closed; the distance behind one is longer than
    the straight line, as a navigation function's level sets bend round obstacles."""
    goal = np.array([100.0, 250.0])
    field = wavefront(goal, np.array([[250.0, 250.0, 40.0]]), 20.0, 500.0, 500.0, 10.0)
    assert np.isinf(field[25, 25]) and np.isinf(field[25, 30])  # the obstacle's centre and its grown rim
    behind = field[25, 32]  # (325, 255): straight behind the obstacle from the goal
    assert behind > 1.05 * math.hypot(325 - 100, 5)


def _play(planner: BoxPlanner, steps: int) -> float:
    """The team follows the leader's plan from the wedged pose; the box's final distance to the goal."""
    cfg = WorldConfig(n_obstacles=0)
    world = World(cfg)
    world.reset(0)
    world.set_layout(WEDGED_BOX, WEDGED_GOAL, WEDGED_OBSTACLES)
    for _ in range(steps):
        if world.step(list(planner.plan(world.pose, world.goal, world.obstacles[world.active]))).reached:
            break
    return math.hypot(world.pose[0] - WEDGED_GOAL[0], world.pose[1] - WEDGED_GOAL[1])


def test_the_search_leaves_a_wedge_that_potential_descent_cannot():
    """From the trap, 300 planned steps: the search planner takes the box well towards the goal;
    the potential step of §2.4.2 stays within a box length of where it was."""
    start = math.hypot(WEDGED_BOX[0] - WEDGED_GOAL[0], WEDGED_BOX[1] - WEDGED_GOAL[1])
    cfg = WorldConfig(n_obstacles=0)
    assert _play(BoxPlanner(cfg, method="search"), 300) < start - 150
    assert _play(BoxPlanner(cfg, method="potential"), 300) > start - 60


def test_a_committed_path_is_followed_and_a_surprise_makes_it_search_again():
    """The leader plans once and hands out the path step by step; a box that is not where the
    path said (a blocked push, a moved obstacle) gets a fresh search."""
    cfg = WorldConfig(n_obstacles=0)
    planner = BoxPlanner(cfg)
    obstacles = np.array(WEDGED_OBSTACLES)
    first = planner.plan(WEDGED_BOX, WEDGED_GOAL, obstacles)
    assert len(planner._path) > 0
    expected = planner._path[0]
    assert planner.plan(expected[0], WEDGED_GOAL, obstacles) == expected[1]
    elsewhere = np.array([300.0, 400.0, 0.0])
    pushed = planner.plan(elsewhere, WEDGED_GOAL, obstacles)  # not on the path: a new one from here
    out, pose = np.zeros(7), elsewhere.copy()
    from world.kernel import step_box

    step_box(pose, obstacles, np.ones(len(obstacles), dtype=np.bool_), np.array(WEDGED_GOAL), np.array(pushed),
             planner.forces, planner.contacts, planner.directions, planner.params, out)
    assert np.allclose(planner._path[0][0], pose) and len(first) == cfg.n_robots


def test_planner_method_must_be_known():
    with pytest.raises(ValueError, match="method"):
        BoxPlanner(WorldConfig(), method="magic")
