"""What both forms of the entry-indexed reward filter share (`entry_filter`: the covariance form,
`entry_info`: the information form): a step checked before it changes anything, room made
before it is taken, and the arrays a learner saves beside its tables (``kf_<name>``)."""

from __future__ import annotations

import math
from types import ModuleType
from typing import Any

import numpy as np

from learning.learners.noise import NoiseEstimate

__all__ = ["EntryIndexedFilter"]


class EntryIndexedFilter(NoiseEstimate):
    """A filter over |S| × width entries whose arrays ``f`` a kernel module ``ops`` steps with the
    functions `NEEDS_ROOM` and `STEP` names."""

    indexed_by_entry = True
    NEEDS_ROOM: str
    STEP: str
    f: Any
    ops: ModuleType

    @property
    def n_states(self) -> int:
        raise NotImplementedError

    @property
    def width(self) -> int:
        return int(self.f.slot_of.shape[1])

    def grown(self, f: Any) -> Any:
        """The arrays with room for the next step."""
        raise NotImplementedError

    def to_arrays(self) -> dict[str, np.ndarray]:
        raise NotImplementedError

    def from_arrays(self, arrays: dict[str, np.ndarray]) -> Any:
        """The arrays a saved filter gives, checked against this one's shape."""
        raise NotImplementedError

    def update(self, state: int, code: int, g: float) -> float:
        """Filter the global reward of a step taken in entry (state, code)."""
        if not 0 <= state < self.n_states:
            raise ValueError(f"state: {state} outside 0..{self.n_states - 1}")
        if not 0 <= code < self.width:
            raise ValueError(f"code: {code} outside 0..{self.width - 1}")
        if not math.isfinite(g):
            raise ValueError(f"g: the global reward must be finite, got {g}")
        needs_room, step = getattr(self.ops, self.NEEDS_ROOM), getattr(self.ops, self.STEP)
        while needs_room(self.f):
            self.f = self.grown(self.f)
        return float(step(self.f, int(state), int(code), float(g)))

    def saved(self) -> dict[str, np.ndarray]:
        """The filter as a learner saves it beside its tables (``kf_<name>``)."""
        return {f"kf_{k}": v for k, v in self.to_arrays().items()}

    def restore_saved(self, arrays: dict[str, np.ndarray]) -> None:
        """Load the ``kf_*`` arrays of a saved learner; ValueError naming what does not fit."""
        self.f = self.from_arrays({k[3:]: v for k, v in arrays.items() if k.startswith("kf_")})
