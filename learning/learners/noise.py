"""What the reward filters report of their noise process (thesis §4.2.2.3), shared by the
state-indexed and the entry-indexed filter; the estimate itself is a kernel (`noise_parameters`
in `learning.compiled.noise` and `learning.learners.plain`)."""

from __future__ import annotations

from typing import Any

__all__ = ["NoiseEstimate", "check_noise_settings"]


def check_noise_settings(window: int, var0: float, min_var: float) -> None:
    """ValueError naming the setting of §4.2.2.3's estimate that cannot work."""
    if window < 2:
        raise ValueError(f"window: need at least 2 b̂ values to estimate μ and σ², got {window}")
    if var0 <= 0:
        raise ValueError(f"var0: σ² must be > 0, got {var0}")
    if min_var <= 0:
        raise ValueError(f"min_var: the σ² floor must be > 0, got {min_var}")


class NoiseEstimate:
    """What both reward filters report of their noise process: their arrays ``f`` hold the
    scalars ``f.sc`` (step count at ``T``, μ at ``MU``, σ² at ``VAR``) and the b̂ ring ``f.history``."""

    f: Any
    T: int = 0
    MU: int
    VAR: int

    @property
    def steps(self) -> int:
        return int(self.f.sc[self.T])

    @property
    def mu(self) -> float:
        return float(self.f.sc[self.MU])

    @property
    def variance(self) -> float:
        return float(self.f.sc[self.VAR])

    @property
    def bias(self) -> float:
        """b̂ after the latest step."""
        t = self.steps
        return float(self.f.history[(t - 1) % len(self.f.history)]) if t else 0.0
