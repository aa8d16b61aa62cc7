"""A fixed-base planar two-link arm (thesis §2.7.1): the joint-space model of eq 2.10,
D(q)q̈ + C(q, q̇)q̇ + g(q) = τ, in the horizontal plane (g = 0), with the masses at the
distal ends of the links; independent-joint PD control; and its end effector driven by
the hybrid force/position scheme of §6.5 through the Jacobian transpose (τ = Jᵀ·u).
The thesis's heterogeneous team (Fig 3.12) pairs such an arm with a mobile robot."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["PlanarArm", "JointPD", "EndEffectorHybrid"]


@dataclass(frozen=True)
class PlanarArm:
    l1: float = 0.5  # m
    l2: float = 0.4
    m1: float = 2.0  # kg, at the end of each link
    m2: float = 1.0
    damping: float = 0.05  # joint friction, N·m·s

    def inertia(self, q: np.ndarray) -> np.ndarray:
        """D(q) of eq 2.10."""
        c2 = math.cos(q[1])
        m2, l1, l2 = self.m2, self.l1, self.l2
        d11 = (self.m1 + m2) * l1 ** 2 + m2 * l2 ** 2 + 2 * m2 * l1 * l2 * c2
        d12 = m2 * l2 ** 2 + m2 * l1 * l2 * c2
        return np.array([[d11, d12], [d12, m2 * l2 ** 2]])

    def coriolis(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """C(q, q̇) of eq 2.10 (Christoffel symbols of D)."""
        h = -self.m2 * self.l1 * self.l2 * math.sin(q[1])
        return np.array([[h * dq[1], h * (dq[0] + dq[1])], [-h * dq[0], 0.0]])

    def forward(self, q: np.ndarray) -> np.ndarray:
        """End-effector position."""
        return np.array([self.l1 * math.cos(q[0]) + self.l2 * math.cos(q[0] + q[1]),
                         self.l1 * math.sin(q[0]) + self.l2 * math.sin(q[0] + q[1])])

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        s1, c1 = math.sin(q[0]), math.cos(q[0])
        s12, c12 = math.sin(q[0] + q[1]), math.cos(q[0] + q[1])
        return np.array([[-self.l1 * s1 - self.l2 * s12, -self.l2 * s12], [self.l1 * c1 + self.l2 * c12, self.l2 * c12]])

    def inverse(self, p: np.ndarray, elbow_up: bool = False) -> np.ndarray:
        """Joint angles reaching ``p``; ValueError outside the workspace."""
        x, y = float(p[0]), float(p[1])
        c2 = (x * x + y * y - self.l1 ** 2 - self.l2 ** 2) / (2 * self.l1 * self.l2)
        if not -1.0 <= c2 <= 1.0:
            raise ValueError(f"point {p}: outside the arm's reach ({abs(self.l1 - self.l2)}..{self.l1 + self.l2} m)")
        q2 = math.acos(c2) * (1 if not elbow_up else -1)
        q1 = math.atan2(y, x) - math.atan2(self.l2 * math.sin(q2), self.l1 + self.l2 * math.cos(q2))
        return np.array([q1, q2])

    def step(self, q: np.ndarray, dq: np.ndarray, tau: np.ndarray, dt: float,
             external: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Semi-implicit Euler on eq 2.10; ``external`` is a force on the end effector (adds Jᵀ·f)."""
        t = np.asarray(tau, float) - self.damping * dq
        if external is not None:
            t = t + self.jacobian(q).T @ external
        ddq = np.linalg.solve(self.inertia(q), t - self.coriolis(q, dq) @ dq)
        dq2 = dq + ddq * dt
        return q + dq2 * dt, dq2


@dataclass(frozen=True)
class JointPD:
    """Independent-joint PD control (§2.7.1): τᵢ = Kpᵢ(q_dᵢ − qᵢ) − Kdᵢ q̇ᵢ."""

    kp: tuple[float, float] = (40.0, 25.0)
    kd: tuple[float, float] = (8.0, 4.0)

    def torque(self, q: np.ndarray, dq: np.ndarray, q_goal: np.ndarray) -> np.ndarray:
        return np.asarray(self.kp) * (np.asarray(q_goal) - q) - np.asarray(self.kd) * dq


@dataclass(frozen=True)
class EndEffectorHybrid:
    """§6.5 at the end effector, task frame (n, t): position-controlled where L has a 1,
    force-controlled where L′ = I − L has one; τ = Jᵀ·(R·u) with R the task frame."""

    kp: float = 400.0
    kd: float = 40.0
    kf: float = 0.5
    kd_force: float = 8.0  # damping along the force-controlled direction: a stiff contact would ring

    def torque(self, arm: PlanarArm, q: np.ndarray, dq: np.ndarray, selection: np.ndarray, x_goal: np.ndarray,
               normal: np.ndarray, force_goal: float, force_measured: float) -> np.ndarray:
        L = np.asarray(selection, float)
        n = np.asarray(normal, float) / np.linalg.norm(normal)
        R = np.column_stack([n, [-n[1], n[0]]])  # task frame → world
        x, v = arm.forward(q), arm.jacobian(q) @ dq
        e, de = R.T @ (np.asarray(x_goal) - x), R.T @ (-v)
        force = np.array([force_goal + self.kf * (force_goal - force_measured), 0.0]) + self.kd_force * de
        u = L @ (self.kp * e + self.kd * de) + (np.eye(2) - L) @ force
        return arm.jacobian(q).T @ (R @ u)
