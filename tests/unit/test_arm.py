"""The fixed-base planar arm (thesis §2.7.1, eq 2.10): its model, independent-joint PD
control, and hybrid force/position control of its end effector (§6.5)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robot_model.control.arm import EndEffectorHybrid, JointPD, PlanarArm

ARM = PlanarArm()


def test_forward_and_inverse_kinematics_agree():
    rng = np.random.default_rng(1)
    for _ in range(20):
        q = rng.uniform([-math.pi, 0.2], [math.pi, math.pi - 0.2])
        np.testing.assert_allclose(ARM.forward(ARM.inverse(ARM.forward(q))), ARM.forward(q), atol=1e-9)
    with pytest.raises(ValueError, match="outside the arm's reach"):
        ARM.inverse(np.array([2.0, 0.0]))


def test_the_inertia_matrix_is_symmetric_positive_definite_and_energy_is_conserved_without_torque():
    """eq 2.10: D(q) is SPD; with C from D's Christoffel symbols and no friction or torque the
    kinetic energy ½q̇ᵀDq̇ stays constant."""
    arm = PlanarArm(damping=0.0)
    q, dq = np.array([0.3, 1.1]), np.array([1.0, -0.5])
    D = arm.inertia(q)
    assert np.allclose(D, D.T) and np.all(np.linalg.eigvalsh(D) > 0)
    e0 = 0.5 * dq @ arm.inertia(q) @ dq
    for _ in range(2000):
        q, dq = arm.step(q, dq, np.zeros(2), 1e-4)
    assert 0.5 * dq @ arm.inertia(q) @ dq == pytest.approx(e0, rel=1e-2)


def test_independent_joint_pd_brings_the_joints_to_their_targets():
    pd = JointPD()
    rng = np.random.default_rng(2)
    for _ in range(5):
        q, dq = rng.uniform(-1, 1, 2), np.zeros(2)
        goal = rng.uniform(-1, 1, 2)
        for _ in range(6000):
            q, dq = ARM.step(q, dq, pd.torque(q, dq, goal), 1e-3)
        np.testing.assert_allclose(q, goal, atol=1e-3)


def test_hybrid_control_presses_on_a_wall_with_the_desired_force_and_holds_position_along_it():
    """§6.5 with L = diag(0, 1): the end effector pushes a stiff wall at x = 0.6 m with 10 N
    along the normal while its position along the wall is held at y = 0.2 m."""
    ctrl, k_wall = EndEffectorHybrid(), 20000.0
    q, dq = ARM.inverse(np.array([0.55, 0.2])), np.zeros(2)
    normal, L = np.array([1.0, 0.0]), np.diag([0.0, 1.0])
    forces = []
    for i in range(8000):
        x = ARM.forward(q)
        pen = max(0.0, x[0] - 0.6)
        contact = k_wall * pen  # what the wall pushes back with
        tau = ctrl.torque(ARM, q, dq, L, np.array([0.6, 0.2]), normal, 10.0, contact)
        q, dq = ARM.step(q, dq, tau, 1e-4, external=np.array([-contact, 0.0]))
        if i > 6000:
            forces.append(contact)
    assert np.mean(forces) == pytest.approx(10.0, rel=0.1)
    assert ARM.forward(q)[1] == pytest.approx(0.2, abs=2e-3)
