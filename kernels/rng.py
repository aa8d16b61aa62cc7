"""A small explicit-state PRNG (xoshiro256**) usable inside numba kernels.

Team Q-learning needs every robot to draw the *same* exploration numbers from a shared
seed, in one process or many (thesis §3.5.1; docs/architecture.md §4), so the generator is part of
the contract between processes and lives here. Its state is a ``uint64[4]`` array owned
by the caller: there is no global generator anywhere.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, uint64

from kernels.rng_state import new_state, state_from_generator

__all__ = ["new_state", "next_u64", "uniform", "randint", "state_from_generator"]

_MASK = (1 << 64) - 1


@njit(cache=True, inline="always")
def _rotl(x: np.uint64, k: int) -> np.uint64:
    return (x << uint64(k)) | (x >> uint64(64 - k))


@njit(cache=True)
def next_u64(state: np.ndarray) -> np.uint64:
    """Advance ``state`` in place and return the next 64-bit output."""
    s0, s1, s2, s3 = state[0], state[1], state[2], state[3]
    result = _rotl(s1 * uint64(5), 7) * uint64(9)
    t = s1 << uint64(17)
    s2 ^= s0
    s3 ^= s1
    s1 ^= s2
    s0 ^= s3
    s2 ^= t
    s3 = _rotl(s3, 45)
    state[0], state[1], state[2], state[3] = s0, s1, s2, s3
    return result


@njit(cache=True)
def uniform(state: np.ndarray) -> float:
    """A double in [0, 1) with 53 random bits."""
    return float(next_u64(state) >> uint64(11)) * (1.0 / 9007199254740992.0)


@njit(cache=True)
def normal(state: np.ndarray) -> float:
    """A standard normal draw (Box–Muller from two uniforms; the second value is not kept)."""
    u1 = 1.0 - uniform(state)  # in (0, 1]: log stays finite
    u2 = uniform(state)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


@njit(cache=True)
def randint(state: np.ndarray, n: int) -> int:
    """An integer in [0, n), by rejection so that every value is equally likely."""
    un = uint64(n)
    limit = uint64(0xFFFFFFFFFFFFFFFF) - (uint64(0xFFFFFFFFFFFFFFFF) % un)
    while True:
        x = next_u64(state)
        if x < limit:
            return np.int64(x % un)
