"""The first-version decision maker (thesis §3.3): the Fig 3.5 state, Fig 3.6 strategies,
the GA of Fig 3.7 with the fitness of eq 3.9–3.10, Q-learning with eq 3.7–3.8, and the
RL/GA arbitrator of Fig 3.8."""

from __future__ import annotations

import math

import numpy as np
import pytest

from first_version.fitness import FitnessWeights, fitness, polygon_area, removable_in_path
from first_version.ga import GeneticAlgorithm
from first_version.learning import EvolutionArbitrator, StrategyQ, progress_reward
from first_version.strategy import SWEEP, Push, boundary_point, net_wrench, state_code

HL, HW = 30.0, 20.0  # the §3.3.3 box: 60 × 40
BOX, GOAL = (100.0, 100.0, 0.0), (380.0, 370.0)


def test_state_is_the_goal_angle_and_the_16_sector_obstacle_code():
    """Fig 3.5: an obstacle at 100° round the box sets sector 4 (22.5° each); one far away sets nothing."""
    obstacles = np.array([[100 + 40 * math.cos(math.radians(100)), 100 + 40 * math.sin(math.radians(100)), 5.0],
                          [350.0, 50.0, 5.0]])
    theta_bin, code = state_code(BOX, (100.0, 300.0), obstacles, radius=60.0)
    assert code == 1 << 4 and theta_bin == 4  # the goal straight up: 90° → bin 4


def test_a_push_point_lies_on_the_box_and_pushes_inwards():
    assert boundary_point(0.0, HL, HW) == ((30.0, 0.0), (-1.0, 0.0))
    assert boundary_point(90.0, HL, HW)[1] == (0.0, -1.0)
    (x, y), _ = boundary_point(45.0, HL, HW)
    assert (x, y) == pytest.approx((20.0, 20.0))  # the ray meets the long side first


def test_opposed_pushes_cancel_and_a_single_one_turns_the_box():
    force, torque, _ = net_wrench((Push(0.0, 0.0, 10.0), Push(180.0, 0.0, 10.0)), BOX, HL, HW)
    assert np.allclose(force, 0) and torque == pytest.approx(0)
    _, torque, _ = net_wrench((Push(90.0, 30.0, 10.0),), BOX, HL, HW)
    assert torque != 0


def test_fitness_prefers_a_net_force_towards_the_goal():
    """eq 3.10: the k2 (1 + cos θ)² term; every other term equal between the two."""
    toward = (Push(225.0, 0.0, 10.0),)  # pushing from the lower left, towards the upper right
    away = (Push(45.0, 0.0, 10.0),)
    none = np.zeros((0, 3))
    assert fitness(toward, BOX, GOAL, none, False, HL, HW) > fitness(away, BOX, GOAL, none, False, HL, HW)


def test_sweeping_scores_C_with_a_removable_obstacle_in_the_path_and_0_without():
    """eq 3.9."""
    w = FitnessWeights()
    assert fitness(SWEEP, BOX, GOAL, np.zeros((0, 3)), True, HL, HW, w) == w.C
    assert fitness(SWEEP, BOX, GOAL, np.zeros((0, 3)), False, HL, HW, w) == 0.0


def test_the_ga_improves_fitness_over_generations_on_a_fixed_state():
    """Fig 3.7 on one world state: the best fitness grows and, with the best carried over, never falls."""
    ga = GeneticAlgorithm(n_robots=3)
    obstacles = np.array([[200.0, 150.0, 15.0]])
    best, score = ga.run(lambda s: fitness(s, BOX, GOAL, obstacles, False, HL, HW), np.random.default_rng(3),
                         generations=40)
    assert best != SWEEP and score == ga.history[-1]
    assert ga.history[-1] > ga.history[0] and all(b >= a for a, b in zip(ga.history, ga.history[1:]))


def test_sweeping_is_chosen_when_a_removable_obstacle_blocks_the_path_and_never_otherwise():
    """§3.3.2.2: sweeping is always in the population; it wins exactly when it is needed."""
    blocking = np.array([[160.0, 158.0, 12.0]])  # on the line from the box to the goal
    aside = np.array([[100.0, 300.0, 12.0]])
    assert removable_in_path(BOX, GOAL, blocking, np.array([True]), reach=150.0, clearance=HW)
    assert not removable_in_path(BOX, GOAL, aside, np.array([True]), reach=150.0, clearance=HW)
    assert not removable_in_path(BOX, GOAL, blocking, np.array([False]), reach=150.0, clearance=HW)
    for seed in range(5):
        for obstacles, needed in ((blocking, True), (aside, False)):
            ga = GeneticAlgorithm(n_robots=3)
            best, _ = ga.run(lambda s, o=obstacles, n=needed: fitness(s, BOX, GOAL, o, n, HL, HW),
                             np.random.default_rng(seed), generations=10)
            assert (best == SWEEP) is needed


def test_q_learning_update_follows_eq_3_7_with_progress_as_reward():
    q = StrategyQ(catalogue=[SWEEP, (Push(0.0, 0.0, 5.0),)], eta=0.8, gamma=0.9)
    q.values((1, 2))[:] = [0.0, 1.0]
    q.values((1, 3))[:] = [2.0, 0.5]
    r = progress_reward(100.0, 96.0)
    q.learn((1, 2), 1, r, (1, 3))
    assert r == 4.0 and q.values((1, 2))[1] == pytest.approx(0.2 * 1.0 + 0.8 * (4.0 + 0.9 * 2.0))


def test_the_arbitrator_takes_the_learner_seven_times_in_ten():
    """Fig 3.8: P(RL) = 0.7, P(GA) = 0.3 (a 4σ band over 2000 seeded draws)."""
    arb, rng = EvolutionArbitrator(), np.random.default_rng(5)
    for _ in range(2000):
        arb.choose("rl", "ga", rng)
    assert abs(arb.share_learning - 0.7) < 4 * math.sqrt(0.21 / 2000)


def test_polygon_area_of_the_push_points():
    assert polygon_area([(0, 0), (2, 0), (2, 1), (0, 1)]) == pytest.approx(2.0)
    assert polygon_area([(0, 0), (1, 1)]) == 0.0


def test_the_goal_switch_run_reaches_the_new_goal():
    """Fig 3.11 (§3.3.3, a world without obstacles): the goal moves from (380, 370) to
    (385, 60) mid-run; the team, steered by the learning/evolution agent, gets the box there."""
    from first_version.system import FirstVersionWorld, LearningEvolutionAgent, run

    world = FirstVersionWorld()
    result = run(world, LearningEvolutionAgent(rng=np.random.default_rng(1)), max_steps=400,
                 goal_switch=(40, (385.0, 60.0)))
    assert result["reached"] and world.goal == (385.0, 60.0)
    trace = result["trace"]
    assert math.dist(trace[40], (380.0, 370.0)) < math.dist(trace[0], (380.0, 370.0))  # it was heading for the first


def test_a_removable_obstacle_in_the_way_is_swept_and_the_run_goes_on():
    """Fig 3.12: sweeping clears the path, then the pushing resumes and the goal is reached."""
    from first_version.system import FirstVersionWorld, LearningEvolutionAgent, run

    world = FirstVersionWorld(obstacles=np.array([[160.0, 158.0, 12.0]]), removable=np.array([True]))
    result = run(world, LearningEvolutionAgent(rng=np.random.default_rng(2)), max_steps=400)
    assert world.swept == 1 and result["sweeps"] >= 1 and result["reached"]


def test_an_arms_push_beyond_its_reach_has_no_force():
    """§2.7.1: a fixed-base arm only pushes inside its workspace."""
    from first_version.system import FirstVersionWorld

    world = FirstVersionWorld(box=(300.0, 300.0, 0.0), team=("arm",), arm_base=(0.0, 0.0), arm_links=(150.0, 100.0))
    assert not world.reaches((270.0, 300.0)) and world.feasible((Push(180.0, 0.0, 10.0),))[0].force == 0.0
    near = FirstVersionWorld(box=(150.0, 100.0, 0.0), team=("arm",), arm_base=(0.0, 0.0), arm_links=(150.0, 100.0))
    assert near.feasible((Push(180.0, 0.0, 10.0),))[0].force == 10.0


def test_in_the_mixed_team_the_mobile_robot_sweeps_while_the_arm_holds_the_box():
    """Fig 3.12: arm + mobile robot; a removable obstacle in the path is swept by the mobile
    robot (the arm cannot leave its base) while the box stays put, and the box reaches the goal."""
    from first_version.system import FirstVersionWorld, LearningEvolutionAgent, run

    world = FirstVersionWorld(box=(100.0, 100.0, 0.0), goal=(300.0, 300.0), team=("arm", "mobile"),
                              arm_base=(150.0, 150.0), arm_links=(220.0, 180.0),
                              obstacles=np.array([[170.0, 170.0, 12.0]]), removable=np.array([True]))
    result = run(world, LearningEvolutionAgent(n_robots=2, rng=np.random.default_rng(4)), max_steps=400)
    assert world.sweepers == [1] and result["reached"]
    only_arm = FirstVersionWorld(team=("arm",), obstacles=np.array([[160.0, 158.0, 12.0]]), removable=np.array([True]))
    assert not only_arm.sweep_needed()  # no mobile robot: sweeping is not on offer


def test_the_robots_wander_until_one_finds_the_box_and_leads():
    """§3.3.3 (Fig 3.9): scattered out of sight, the robots wander; the first to see the box leads."""
    from first_version.system import FirstVersionWorld, search_box

    world = FirstVersionWorld(box=(200.0, 200.0, 0.0))
    for seed in range(3):
        leader, ticks, poses = search_box(world, 3, np.random.default_rng(seed), sight=60.0)
        assert leader is not None and ticks > 1
        assert math.dist(poses[leader][:2], world.box[:2]) < 60.0
        assert all(5 <= p[0] <= 395 and 5 <= p[1] <= 395 for p in poses)  # nobody left the world
