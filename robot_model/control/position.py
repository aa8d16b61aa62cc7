"""The position controller of Siegwart & Nourbakhsh (2004) used by the thesis (eq 2.16–2.22).

In polar coordinates about the goal pose, ρ is the distance, α the bearing of the goal
seen from the robot's heading and β the remaining heading error; v = k_ρ ρ and
ω = k_α α + k_β β drive (ρ, α, β) to zero, locally exponentially when eq 2.22 holds
(k_ρ > 0, k_β < 0, k_α − k_ρ > 0). The thesis prints the goal heading as 0; we express
the robot in the goal's frame so any goal heading works. A goal behind the robot
(α outside (−π/2, π/2]) is approached backwards, as Siegwart & Nourbakhsh do. Within
``arrive`` of the goal position the bearing α is numerically meaningless, so the robot
only turns to the goal heading there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from robot_model.control.kinematics import wrap_angle

__all__ = ["PositionController", "polar_error"]


def polar_error(pose: tuple[float, float, float], goal: tuple[float, float, float]) -> tuple[float, float, float]:
    """(ρ, α, β) of eq 2.18–2.21, in the goal's frame."""
    gx, gy, gth = goal
    c, s = math.cos(gth), math.sin(gth)
    dx0, dy0 = pose[0] - gx, pose[1] - gy
    x, y = c * dx0 + s * dy0, -s * dx0 + c * dy0  # robot position in the goal frame
    th = wrap_angle(pose[2] - gth)
    dx, dy = -x, -y  # eq 2.18: goal minus robot
    rho = math.hypot(dx, dy)
    alpha = wrap_angle(-th + math.atan2(dy, dx))  # eq 2.20
    beta = wrap_angle(-th - alpha)  # eq 2.21
    return rho, alpha, beta


@dataclass(frozen=True)
class PositionController:
    k_rho: float = 0.6
    k_alpha: float = 2.0
    k_beta: float = -0.8
    v_max: float = math.inf
    w_max: float = math.inf
    arrive: float = 0.5  # within this distance the bearing α is numerically meaningless: turn in place

    def __post_init__(self) -> None:
        if not self.k_rho > 0:
            raise ValueError(f"k_rho: must be > 0 for stability (eq 2.22), got {self.k_rho}")
        if not self.k_beta < 0:
            raise ValueError(f"k_beta: must be < 0 for stability (eq 2.22), got {self.k_beta}")
        if not self.k_alpha - self.k_rho > 0:
            raise ValueError(f"k_alpha: must exceed k_rho for stability (eq 2.22), got k_alpha={self.k_alpha}, "
                             f"k_rho={self.k_rho}")
        if self.v_max <= 0 or self.w_max <= 0:
            raise ValueError("v_max, w_max: must be > 0")
        if self.arrive <= 0:
            raise ValueError(f"arrive: must be > 0, got {self.arrive}")

    def command(self, pose: tuple[float, float, float], goal: tuple[float, float, float]) -> tuple[float, float]:
        """(v, ω) for the robot at ``pose`` heading for ``goal`` (eq 2.16–2.17), saturated
        with the ratio v/ω kept so the path's shape is the unsaturated one's."""
        rho, alpha, beta = polar_error(pose, goal)
        if rho < self.arrive:  # at the goal position: only the heading is left (β = θ_goal − θ there)
            w = self.k_alpha * wrap_angle(goal[2] - pose[2])
            return 0.0, max(-self.w_max, min(self.w_max, w))
        sign = 1.0
        if not -math.pi / 2 < alpha <= math.pi / 2:  # the goal is behind: drive backwards
            sign = -1.0
            alpha = wrap_angle(alpha + math.pi)
            beta = wrap_angle(beta + math.pi)
        v = sign * self.k_rho * rho
        w = self.k_alpha * alpha + self.k_beta * beta
        scale = max(abs(v) / self.v_max, abs(w) / self.w_max, 1.0)
        return v / scale, w / scale
