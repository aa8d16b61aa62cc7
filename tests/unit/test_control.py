"""Low-level control (thesis §2.7.2, §6.5): differential-drive kinematics, the Siegwart
position controller and hybrid force/position control."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robot_model.control.hybrid import APPROACH, PUSH, HybridController
from robot_model.control.kinematics import (body_to_wheels, integrate, wheels_to_body,
                                                        wrap_angle)
from robot_model.control.position import PositionController, polar_error


def test_equal_wheel_speeds_drive_straight_and_opposite_ones_turn_in_place():
    """eq 2.12: v = r(ω₁+ω₂)/2, ω = r(ω₁−ω₂)/(2l)."""
    assert wheels_to_body(2.0, 2.0, r=0.1, l=0.2) == pytest.approx((0.2, 0.0))
    assert wheels_to_body(1.0, -1.0, r=0.1, l=0.2) == pytest.approx((0.0, 0.5))
    assert body_to_wheels(*wheels_to_body(1.3, -0.4, 0.1, 0.2), 0.1, 0.2) == pytest.approx((1.3, -0.4))


def test_integration_follows_the_arc_of_constant_v_and_w():
    """eq 2.11 integrated exactly: a quarter circle of radius v/ω ends where geometry says."""
    x, y, th = integrate((0.0, 0.0, 0.0), v=1.0, w=math.pi / 2, dt=1.0)
    r = 1.0 / (math.pi / 2)
    assert (x, y, th) == pytest.approx((r, r, math.pi / 2))
    assert integrate((1.0, 2.0, math.pi), 2.0, 0.0, 0.5) == pytest.approx((0.0, 2.0, math.pi))


def test_wrap_angle_maps_into_minus_pi_to_pi():
    assert wrap_angle(3 * math.pi) == pytest.approx(math.pi)
    assert wrap_angle(-math.pi / 2 - 2 * math.pi) == pytest.approx(-math.pi / 2)


@pytest.mark.parametrize("gains, bad", [((0.0, 2.0, -0.5), "k_rho"), ((0.5, 2.0, 0.1), "k_beta"),
                                        ((0.5, 0.4, -0.5), "k_alpha")])
def test_controller_refuses_gains_that_break_the_stability_conditions(gains, bad):
    """eq 2.22: k_ρ > 0, k_β < 0, k_α − k_ρ > 0 are checked at construction."""
    with pytest.raises(ValueError, match=bad):
        PositionController(*gains)


def test_polar_error_of_a_robot_facing_the_goal_is_pure_distance():
    """eq 2.18–2.21: facing the goal along the goal heading, α = β = 0."""
    rho, alpha, beta = polar_error((0.0, 0.0, 0.0), (5.0, 0.0, 0.0))
    assert (rho, alpha, beta) == pytest.approx((5.0, 0.0, 0.0))


def drive(ctrl: PositionController, pose, goal, dt=0.02, steps=4000):
    for _ in range(steps):
        v, w = ctrl.command(pose, goal)
        pose = integrate(pose, v, w, dt)
    return pose


def test_controller_drives_a_diff_drive_robot_from_random_poses_to_the_goal_pose():
    """§2.7.2, Fig 2.12: from random start poses (goal ahead or behind) the closed loop
    reaches the goal position and heading within tolerance."""
    rng = np.random.default_rng(11)
    ctrl = PositionController(k_rho=0.6, k_alpha=2.0, k_beta=-0.8, v_max=40.0, w_max=2.0)
    for _ in range(25):
        start = (*rng.uniform(-300, 300, 2), rng.uniform(-math.pi, math.pi))
        goal = (*rng.uniform(-300, 300, 2), rng.uniform(-math.pi, math.pi))
        x, y, th = drive(ctrl, start, goal)
        assert math.hypot(x - goal[0], y - goal[1]) < 1.0
        assert abs(wrap_angle(th - goal[2])) < 0.05


def test_saturation_keeps_commands_within_the_limits():
    ctrl = PositionController(v_max=10.0, w_max=0.5)
    v, w = ctrl.command((0.0, 0.0, 0.0), (1000.0, 500.0, 1.0))
    assert abs(v) <= 10.0 + 1e-12 and abs(w) <= 0.5 + 1e-12


def test_hybrid_push_is_force_controlled_along_the_normal_and_position_controlled_across():
    """§6.5: with L = diag(0,1,1) the normal direction follows the force error, the other
    directions the position error; with L = I it is pure position control (the approach)."""
    hc = HybridController(kp=(2.0, 3.0, 4.0), kf=0.5)
    u = hc.command(PUSH, pose_error=np.array([10.0, 1.0, 0.1]), force_desired=10.0, force_measured=6.0)
    assert u == pytest.approx([10.0 + 0.5 * 4.0, 3.0, 0.4])
    u = hc.command(APPROACH, pose_error=np.array([10.0, 1.0, 0.1]), force_desired=10.0, force_measured=6.0)
    assert u == pytest.approx([20.0, 3.0, 0.4])


def test_hybrid_refuses_a_selection_that_is_not_diagonal_zero_one():
    with pytest.raises(ValueError, match="selection"):
        HybridController().command(np.full((3, 3), 0.5), np.zeros(3), 1.0, 0.0)
