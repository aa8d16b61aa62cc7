"""Hybrid force/position control for pushing (thesis §6.5, after Raibert & Craig): in the
task frame at the contact (n along the push, t along the box face), the selection
matrix L picks the position-controlled directions and L′ = I − L the force-controlled
ones. The thesis's two-step strategy: first move to the contact pose (L = I), then push
with a constant force along n while holding position along t and the heading
(L = diag(0, 1, 1))."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["HybridController", "APPROACH", "PUSH"]

APPROACH = np.diag([1.0, 1.0, 1.0])  # move to the pose: every direction position-controlled
PUSH = np.diag([0.0, 1.0, 1.0])  # push: force along n; position along t and heading


@dataclass(frozen=True)
class HybridController:
    """Task-frame command u = L·K_p·(x_d − x) + L′·(F_d + K_f·(F_d − F)) over (n, t, θ)."""

    kp: tuple[float, float, float] = (1.0, 1.0, 1.0)
    kf: float = 0.5

    def __post_init__(self) -> None:
        if any(k < 0 for k in self.kp) or self.kf < 0:
            raise ValueError("kp, kf: gains must be >= 0")

    def command(self, selection: np.ndarray, pose_error: np.ndarray, force_desired: float,
                force_measured: float) -> np.ndarray:
        """The (n, t, θ) command: a force along n where L′ selects it, position feedback elsewhere."""
        L = np.asarray(selection, dtype=float)
        if L.shape != (3, 3) or not np.allclose(L, np.diag(np.diag(L))) or not np.all(np.isin(np.diag(L), (0, 1))):
            raise ValueError("selection: a 3×3 diagonal matrix of 0s and 1s (L of the hybrid controller)")
        e = np.asarray(pose_error, dtype=float).reshape(3)
        position = L @ (np.asarray(self.kp) * e)
        force = (np.eye(3) - L) @ np.array([force_desired + self.kf * (force_desired - force_measured), 0.0, 0.0])
        return position + force
