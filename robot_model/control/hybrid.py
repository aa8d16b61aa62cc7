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
        """The (n, t, θ) command: a force along n where L′ selects it, position feedback elsewhere.
        In plain arithmetic on the diagonal: the physics world's force servo calls this every substep."""
        d = _diagonal(selection)
        e = np.asarray(pose_error, dtype=float).reshape(3).tolist()
        push = force_desired + self.kf * (force_desired - force_measured)
        return np.array([d[k] * self.kp[k] * e[k] + (1.0 - d[k]) * (push if k == 0 else 0.0) for k in range(3)])


def _diagonal(selection: np.ndarray) -> tuple[float, float, float]:
    """L's diagonal, once L is checked to be a 3×3 diagonal matrix of 0s and 1s."""
    rows = np.asarray(selection, dtype=float).tolist()
    if (len(rows) != 3 or any(len(r) != 3 for r in rows)
            or any(rows[i][j] != 0.0 for i in range(3) for j in range(3) if i != j)
            or any(rows[k][k] not in (0.0, 1.0) for k in range(3))):
        raise ValueError("selection: a 3×3 diagonal matrix of 0s and 1s (L of the hybrid controller)")
    return rows[0][0], rows[1][1], rows[2][2]
