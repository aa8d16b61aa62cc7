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


# Another, met by the trained planner team of seed 0 (round 223 of its evaluation layouts, obstacles
# rounded): the box by the bottom wall, the goal to its east behind two obstacles that come into
# range only as the box moves towards them.
WALL_BOX = (500.7, 137.4, -0.4)
WALL_GOAL = (857.17, 240.11)
WALL_OBSTACLES = [(717.0, 615.0, 13.0), (649.0, 395.0, 22.0), (207.0, 82.0, 35.0), (592.0, 449.0, 18.0),
                  (673.0, 120.0, 27.0), (254.0, 186.0, 26.0), (361.0, 190.0, 25.0), (357.0, 372.0, 17.0),
                  (734.0, 533.0, 17.0), (85.0, 509.0, 21.0), (521.0, 206.0, 31.0)]


def _play(planner: BoxPlanner, steps: int, box=WEDGED_BOX, goal=WEDGED_GOAL, obstacles=WEDGED_OBSTACLES) -> float:
    """The team follows the leader's plan from ``box``; the box's final distance to the goal."""
    cfg = WorldConfig(n_obstacles=0)
    world = World(cfg)
    world.reset(0)
    world.set_layout(box, goal, obstacles)
    for _ in range(steps):
        if world.step(list(planner.plan(world.pose, world.goal, world.obstacles[world.active]))).reached:
            break
    return math.hypot(world.pose[0] - goal[0], world.pose[1] - goal[1])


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


def test_remembering_the_obstacles_sensed_leads_out_of_a_trap_along_a_wall():
    """§2.5's local environment read as every obstacle sensed this round: from the trap by the
    wall the planner alone takes the box to the goal (within ε_g) in 400 steps."""
    cfg = WorldConfig(n_obstacles=0)
    planner = BoxPlanner(cfg, obstacles="remembered")
    assert _play(planner, 400, WALL_BOX, WALL_GOAL, WALL_OBSTACLES) <= cfg.goal_tolerance


def test_with_only_the_obstacles_sensed_now_the_planner_circles_in_the_same_trap():
    """The literal reading (§2.5: the obstacles around the box now): the guide changes as obstacles
    drop out of range, the planner pushes the box back and forth, and after 400 steps it is no
    nearer the goal than where it began."""
    start = math.hypot(WALL_BOX[0] - WALL_GOAL[0], WALL_BOX[1] - WALL_GOAL[1])
    assert _play(BoxPlanner(WorldConfig(n_obstacles=0)), 400, WALL_BOX, WALL_GOAL, WALL_OBSTACLES) > start


def test_a_remembered_obstacle_stays_out_of_sight_and_is_forgotten_when_seen_gone():
    """The remembered map: an obstacle sensed once is planned around after the box has left its
    range; back in range and no longer there (moved or removed), it is dropped."""
    planner = BoxPlanner(WorldConfig(n_obstacles=0), obstacles="remembered")
    here, far = np.array([200.0, 300.0, 0.0]), np.array([800.0, 300.0, 0.0])
    near_here, near_far = [250.0, 320.0, 20.0], [760.0, 260.0, 20.0]
    planner.obstacles_around(here, np.array([near_here, near_far]))
    around = planner.obstacles_around(far, np.array([near_here, near_far]))
    assert sorted(map(tuple, around.tolist())) == sorted([tuple(near_here), tuple(near_far)])
    around = planner.obstacles_around(here, np.array([near_far]))  # back where the first one was: it is gone
    assert around.tolist() == [near_far]
    planner.start_round()
    assert planner.obstacles_around(far, np.zeros((0, 3))).shape == (0, 3)


def test_sensing_alone_forgets_an_obstacle_out_of_range():
    """The literal reading: the local environment holds only what reaches into the disc now."""
    planner = BoxPlanner(WorldConfig(n_obstacles=0))
    planner.obstacles_around(np.array([200.0, 300.0, 0.0]), np.array([[250.0, 320.0, 20.0]]))
    assert planner.obstacles_around(np.array([800.0, 300.0, 0.0]), np.array([[250.0, 320.0, 20.0]])).shape == (0, 3)


def test_a_search_by_path_leaves_fig_2_3s_cup_by_its_mouth():
    """``target="path"`` in Fig 2.3's cup (its mouth away from the goal): the search stops at a pose
    whose path distance (the wavefront that guides it) is the escape margin below the start's, out
    by the mouth, so farther from the goal in a straight line than where it began."""
    from world.kernel import step_box, step_out
    from world.scenario import TRAP_BOX, TRAP_CUP, TRAP_GOAL

    cfg = WorldConfig(n_obstacles=0)
    planner = BoxPlanner(cfg, target="path")
    box, goal, cup = np.array(TRAP_BOX), np.array(TRAP_GOAL), np.array(TRAP_CUP)
    field = wavefront(goal, cup, min(cfg.box_length, cfg.box_width) / 2 + planner.clearance, cfg.width,
                      cfg.height, 10.0)
    ix, iy = int(box[0] / 10), int(box[1] / 10)
    start = float(field[iy - 3: iy + 4, ix - 3: ix + 4].min())
    path, end, out = planner._search(box, goal, cup), box.copy(), step_out()
    for _, joint in path:
        step_box(end, cup, np.ones(len(cup), dtype=np.bool_), goal, np.array(joint), planner.forces,
                 planner.contacts, planner.directions, planner.params, out)
    assert field[int(end[1] / 10), int(end[0] / 10)] <= start - planner.escape
    assert math.dist(end[:2], goal) > math.dist(box[:2], goal)


def test_planner_readings_must_be_known():
    """The readings are named; a misspelt one is refused, naming the field."""
    with pytest.raises(ValueError, match="target"):
        BoxPlanner(WorldConfig(), target="nearest")
    with pytest.raises(ValueError, match="obstacles"):
        BoxPlanner(WorldConfig(), obstacles="all")


def test_planner_method_must_be_known():
    with pytest.raises(ValueError, match="method"):
        BoxPlanner(WorldConfig(), method="magic")
