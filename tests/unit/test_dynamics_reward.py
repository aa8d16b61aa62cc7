"""Box response (thesis eq 3.12-3.14), the no-overlap rule, and the reward (eq 3.15-3.18),
against values computed by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from world.config import WorldConfig
from world.kinematic import World

F = 10.0  # thesis push force, §3.5.3.4


def world_with(box=(400.0, 300.0, 0.0), goal=(800.0, 300.0), obstacles=(), n_robots=3, **cfg) -> World:
    w = World(WorldConfig(n_robots=n_robots, n_obstacles=0, **cfg), seed=1)
    w.reset()
    w.pose[:] = box
    w.goal[:] = goal
    obs = np.array(obstacles, dtype=np.float64).reshape(-1, 3)
    w.obstacles = obs
    w.active = np.ones(len(obs), dtype=np.bool_)
    w.removable = np.zeros(len(obs), dtype=np.bool_)
    return w


def test_complementary_pushes_translate_without_turning():
    """eq 3.12-3.14 for a1, a3, a4: ΣF = (10, 20), Γ = 0 − 300 + 300 = 0 → Δ = 0.2·(10, 20)."""
    w = world_with()
    w.step([0, 2, 3])
    assert w.pose == pytest.approx([402.0, 304.0, 0.0])


def test_corner_push_turns_the_box_by_c_t_times_torque_degrees():
    """eq 3.14: a3 at (−30, −40) pushing +y: Γ = −30·10 = −300 → α changes by 0.02·(−300) = −6°."""
    w = world_with(n_robots=1)
    w.step([2])
    assert w.pose[0] == pytest.approx(400.0)
    assert w.pose[1] == pytest.approx(302.0)
    assert math.degrees(w.pose[2]) == pytest.approx(-6.0)


def test_push_direction_follows_the_box_heading():
    """eq 3.12-3.13 with α = 90°: a1 pushes along the box's +x, which is world +y."""
    w = world_with(box=(400.0, 300.0, math.pi / 2), n_robots=1)
    w.step([0])
    assert w.pose[:2] == pytest.approx([400.0, 302.0])


def test_move_into_an_obstacle_is_not_made():
    """docs/architecture.md §3: a move that would overlap an obstacle is not made; the box stays."""
    w = world_with(obstacles=[(470.0, 300.0, 9.0)])  # box edge at x=460; 6 units of push would reach 466
    res = w.step([0, 2, 3])
    assert not res.moved
    assert w.pose == pytest.approx([400.0, 300.0, 0.0])


def test_move_out_of_the_world_is_not_made():
    """docs/architecture.md §3: the box stays inside the 950 × 700 world."""
    w = world_with(box=(61.0, 300.0, 0.0), n_robots=1)
    res = w.step([1])  # a2 pushes −x by 2 → left edge at −1
    assert not res.moved and w.pose[0] == pytest.approx(61.0)


def test_distance_reward_is_c_d_times_progress():
    """eq 3.15 and 3.18: 6 units towards the goal, no turn, no obstacle:
    R = 0.7·(0.5·6) + 0.05·(cos 0 − 0.9) + 0.25·1.0 = 2.1 + 0.005 + 0.25."""
    w = world_with()
    res = w.step([0, 0, 0])
    assert res.r_distance == pytest.approx(3.0)
    assert res.r_rotation == pytest.approx(0.1)
    assert res.r_obstacle == pytest.approx(1.0)
    assert res.reward == pytest.approx(2.355)


def test_rotation_reward_is_cos_of_the_turn_minus_0_9():
    """eq 3.16: a 6° turn gives cos 6° − 0.9 = 0.0945."""
    w = world_with(n_robots=1)
    res = w.step([2])
    assert res.r_rotation == pytest.approx(math.cos(math.radians(6.0)) - 0.9)


@pytest.mark.parametrize("obstacle, action, expected", [
    ((400.0, 360.0, 10.0), 2, 1.5 * (0.0 - 0.3)),           # pushing +y straight at it: ψ = 0
    ((400.0, 240.0, 10.0), 2, 1.5 * (1.0 - 0.3)),           # pushing +y straight away: ψ = π
    ((400.0, 360.0, 10.0), 0, 1.5 * (math.sin(math.pi / 4) - 0.3)),  # pushing +x, obstacle at +y: ψ = π/2
])
def test_obstacle_reward_depends_on_angle_to_the_closest_detected_obstacle(obstacle, action, expected):
    """eq 3.17: R_obstacle = 1.5·(sin(ψ/2) − 0.3) with ψ the angle between net force and obstacle."""
    w = world_with(obstacles=[obstacle], n_robots=1)
    assert w.step([action]).r_obstacle == pytest.approx(expected)


def test_obstacle_reward_uses_the_closest_of_several_detected():
    """eq 3.17: only the closest detected obstacle counts (ahead at 55, behind at 65)."""
    w = world_with(obstacles=[(400.0, 355.0, 5.0), (400.0, 235.0, 5.0)], n_robots=1)
    assert w.step([2]).r_obstacle == pytest.approx(-0.45)


def test_reward_weights_combine_the_three_terms():
    """eq 3.18: R = w1·R_distance + w2·R_rotation + w3·R_obstacle for any weights."""
    w = world_with(weights=(0.5, 0.3, 0.2))
    res = w.step([0, 2, 4])
    assert res.reward == pytest.approx(0.5 * res.r_distance + 0.3 * res.r_rotation + 0.2 * res.r_obstacle)
