"""Differential-drive kinematics (eq 2.11–2.12): wheel speeds ↔ body velocities, and the
pose after driving with constant (v, ω) for a time step (exact arc, not Euler)."""

from __future__ import annotations

import math

__all__ = ["wheels_to_body", "body_to_wheels", "integrate", "wrap_angle"]


def wrap_angle(a: float) -> float:
    """An angle in radians mapped into (−π, π]."""
    a = math.fmod(a + math.pi, 2.0 * math.pi)
    if a <= 0.0:
        a += 2.0 * math.pi
    return a - math.pi


def wheels_to_body(omega1: float, omega2: float, r: float, l: float) -> tuple[float, float]:
    """eq 2.12: (v, ω) from the wheel spin speeds; ``r`` wheel radius, ``l`` half the axle."""
    return (r * omega1 / 2 + r * omega2 / 2, r * omega1 / (2 * l) - r * omega2 / (2 * l))


def body_to_wheels(v: float, w: float, r: float, l: float) -> tuple[float, float]:
    """The inverse of eq 2.12: the wheel speeds that give (v, ω)."""
    return ((v + w * l) / r, (v - w * l) / r)


def integrate(pose: tuple[float, float, float], v: float, w: float, dt: float) -> tuple[float, float, float]:
    """eq 2.11 integrated over ``dt`` with constant v and ω (a circular arc, or a line)."""
    x, y, th = pose
    if abs(w) < 1e-12:
        return (x + v * dt * math.cos(th), y + v * dt * math.sin(th), th)
    th2 = th + w * dt
    return (x + v / w * (math.sin(th2) - math.sin(th)), y - v / w * (math.cos(th2) - math.cos(th)), wrap_angle(th2))
