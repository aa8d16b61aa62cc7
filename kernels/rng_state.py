"""A PRNG state for the xoshiro256** generator (`kernels.rng`): a ``uint64[4]`` array derived
from a seed. Plain numpy, so that code which only seeds (a robot's learner) loads no compiler."""

from __future__ import annotations

import numpy as np

__all__ = ["new_state", "state_from_generator"]


def new_state(seed: int | np.random.SeedSequence) -> np.ndarray:
    """Return a fresh generator state derived from ``seed`` through numpy's SeedSequence."""
    seq = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    state = seq.generate_state(4, dtype=np.uint64)
    if not state.any():  # xoshiro's one forbidden state
        state[0] = 1
    return state


def state_from_generator(rng: np.random.Generator) -> np.ndarray:
    """Derive a generator state from a caller's numpy Generator (consumes 4 draws)."""
    state = rng.integers(0, np.iinfo(np.uint64).max, size=4, dtype=np.uint64, endpoint=True)
    if not state.any():
        state[0] = 1
    return state
