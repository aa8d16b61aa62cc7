"""The reward filter indexed by a robot's own Q entry (s, a¹..aⁱ), block-diagonal by world state.

Thesis §4.2.2 filters x = (r(1..N), b) with g_t = r(i_t) + b_t, A = I, noise on b only
(mean μ, variance σ²), Σ2 = 0, x0 = 0, P0 = I. With i_t the *world state*, every action in
a state gets the same r̂ and the filter cannot credit an action (docs/architecture.md §8, "which index").
Here i_t is the entry robot i updates in eq 4.2: e_t = (s_t, a¹..aⁱ), one of
N = |S|·m!/(m−i)! entries. One change to the model keeps it tractable:

* when the world state changes (s_t ≠ s_{t−1}), b forgets its correlation with the
  previous state's entries (P[b, r] ← 0). With ``cut`` it forgets everything (b is
  unknown, the limit P[b, b] → ∞): each state's estimates then compare only the pushes
  tried in it, and since b's jump at a change is then no sample of z, the §4.2.2.3
  estimate of μ and σ² uses only the increments within a state. Otherwise b keeps its
  mean and variance, plus ``change_var``.

Then the posterior is block-diagonal by world state (cross-state covariances start at 0
and no update ever touches two states' entries), so each visited state keeps a k × k
block over its k visited entries (k ≤ m!/(m−i)!, 120 for the third of three robots).
As in `kalman.py`, the exact observation pins b = g − r(e) after every step, so b is
eliminated:

* first step, or the first after a state change: g_t = r(e_t) + b with b independent of
  the block, mean b̂_{t−1} + μ and variance P[e_{t−1}, e_{t−1}] + σ² (+ change_var); with
  ``cut`` a first step after a change tells nothing about r and only pins b;
* same state, new entry: g_t − g_{t−1} − μ = r(e_t) − r(e_{t−1}) + noise of variance σ²;
* same entry: no information on r, b is re-pinned.

A block is its lower triangle packed row by row (`entry_filter_arrays`), grown by half again when full
and compacted with the others, in place, when the blocks they outgrew take half as much (`ef_grown`), so it
holds k(k+1)/2 values and a little room. The pool is reserved whole at the start and committed as it fills.
A step costs at most one rank-1 update of one block's lower triangle (k(k+1) flops); memory grows with
the entries visited. μ and σ² are re-estimated from the b̂ history as in §4.2.2.3. The
tests check every value against a dense filterpy filter of this same model.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from learning.learners.entry_filter_arrays import (_HELD, _MU, _PACKED, _T, _USED, _VAR, ES_FIELDS, EntryFilterArrays,
                                                   new_entry_filter, packed_size)
from learning.learners.entry_indexed import EntryIndexedFilter
from learning.learners.kernels import load_kernels
from learning.learners.noise import check_noise_settings

if TYPE_CHECKING:
    from learning.learners.config import LearnerConfig
    from learning.learners.entry_info import EntryInfoFilter
    from learning.learners.kalman import RewardFilter

__all__ = ["EntryFilter", "EntryFilterArrays", "new_entry_filter", "ef_grown", "ef_compacted", "ef_copy",
           "ef_to_arrays", "ef_from_arrays", "ef_nbytes", "reward_filter", "filtered"]


def _live(f: EntryFilterArrays) -> int:
    """Values the blocks need, each sized to the entries tried in its state."""
    n = f.block_len.astype(np.int64)
    return int((n * (n + 1) // 2).sum())


def ef_compacted(f: EntryFilterArrays, pool_size: int, in_place: bool = False) -> EntryFilterArrays:
    """The same filter in a pool of ``pool_size`` values, each block sized to the entries tried
    in its state and the room the old ones left when they grew filled: ``in_place``, in its own
    pool block by block from the lowest, so a block only ever moves down; else in a new one by
    state, so the same filter gives the same pool however it grew."""
    if in_place and pool_size != f.pool.shape[0]:
        raise ValueError(f"pool_size: {pool_size} is not the pool's own size {f.pool.shape[0]}")
    pool = f.pool if in_place else np.zeros(pool_size, dtype=f.pool.dtype)
    block_at, block_cap = np.full_like(f.block_at, -1), np.zeros_like(f.block_cap)
    at = 0
    visited = np.flatnonzero(f.block_at >= 0)
    for s in visited[np.argsort(f.block_at[visited], kind="stable")] if in_place else visited:
        n = int(f.block_len[s])
        size = packed_size(n)
        pool[at: at + size] = f.pool[int(f.block_at[s]): int(f.block_at[s]) + size]
        block_at[s], block_cap[s] = at, n
        at += size
    sc = f.sc.copy()
    sc[_USED] = sc[_HELD] = at
    return f._replace(pool=pool, block_at=block_at, block_cap=block_cap, sc=sc)


def ef_grown(f: EntryFilterArrays) -> EntryFilterArrays:
    """The filter with room for its next step: compacted (`ef_compacted`) in its own pool while
    the blocks then fill at most two thirds of it, else into one with room for half as much again."""
    live, room = _live(f), packed_size(f.slot_of.shape[1])
    if 3 * (live + room) <= 2 * f.pool.shape[0]:
        return ef_compacted(f, f.pool.shape[0], in_place=True)
    return ef_compacted(f, live + live // 2 + 2 * room)


def ef_copy(f: EntryFilterArrays) -> EntryFilterArrays:
    """A copy with the same room, in fresh zeros: only the pool in use is written (a plain copy
    would write, and commit, the whole reservation)."""
    pool = np.zeros(f.pool.shape, dtype=f.pool.dtype)  # not zeros_like, which writes every page
    used = int(f.sc[_USED])
    pool[:used] = f.pool[:used]
    return EntryFilterArrays(*(pool if name == "pool" else a.copy() for name, a in f._asdict().items()))


class EntryFilter(EntryIndexedFilter):
    """One robot's entry-indexed reward filter with the thesis's defaults (σ² = 0.1, μ = 0, n = 201)."""

    T, MU, VAR = _T, _MU, _VAR
    NEEDS_ROOM, STEP = "ef_needs_room", "ef_step"

    def __init__(self, n_states: int, width: int, *, mu0: float = 0.0, var0: float = 0.1, window: int = 201,
                 min_var: float = 1e-9, change_var: float = 0.0, pool: int | None = None, cut: bool = False,
                 kernels: str = "compiled", dtype: str = "float64") -> None:
        """``kernels``: the compiled arithmetic, or the ``plain`` one a robot process runs;
        ``dtype``: what the covariance blocks are held as (float32 halves them); ``pool``: its
        values (None: every block's full size, reserved, `reserved_pool`)."""
        if n_states <= 0 or width <= 0:
            raise ValueError(f"n_states, width: must be > 0, got {n_states}, {width}")
        check_noise_settings(window, var0, min_var)
        if change_var < 0:
            raise ValueError(f"change_var: must be >= 0, got {change_var}")
        if dtype not in ("float64", "float32"):
            raise ValueError(f"dtype: {dtype!r} is not float64 or float32")
        self.f = new_entry_filter(n_states, width, mu0, var0, window, min_var, change_var, pool, cut, dtype)
        self.ops = load_kernels(kernels)

    @property
    def n_states(self) -> int:
        return int(self.f.slot_of.shape[0])

    @property
    def n_visited(self) -> int:
        return int(self.f.block_len.sum())

    @property
    def nbytes(self) -> int:
        return ef_nbytes(self.f)

    def grown(self, f: EntryFilterArrays) -> EntryFilterArrays:
        return ef_grown(f)

    def to_arrays(self) -> dict[str, np.ndarray]:
        return ef_to_arrays(self.f)

    def from_arrays(self, arrays: dict[str, np.ndarray]) -> EntryFilterArrays:
        return ef_from_arrays(arrays, self.f)

    def estimate(self, state: int, code: int) -> float:
        return float(self.f.r_hat[state, code])

    def covariance(self, state: int) -> tuple[np.ndarray, np.ndarray]:
        """(entry codes, posterior covariance) of the entries of ``state`` seen so far."""
        f = self.f
        n, at = int(f.block_len[state]), int(f.block_at[state])
        if n == 0:
            return np.zeros(0, dtype=np.int32), np.zeros((0, 0))
        low = np.zeros((n, n))
        low[np.tril_indices(n)] = f.pool[at: at + packed_size(n)]
        return f.slot_code[state, :n].copy(), low + np.tril(low, -1).T


def ef_nbytes(f: EntryFilterArrays) -> int:
    """Bytes a filter holds, counting the pool as far as it is used."""
    return sum(a.nbytes for a in f) - f.pool.nbytes + int(f.sc[_USED]) * f.pool.itemsize


def ef_to_arrays(f: EntryFilterArrays) -> dict[str, np.ndarray]:
    """Named copies of the filter's arrays, compacted (`ef_compacted`) to exactly its blocks: the
    same filter gives the same arrays however its pool grew."""
    return {k: v.copy() for k, v in ef_compacted(f, _live(f))._asdict().items()}


def ef_from_arrays(arrays: dict[str, np.ndarray], like: EntryFilterArrays) -> EntryFilterArrays:
    """Inverse of `ef_to_arrays` for a filter shaped like ``like``; ValueError naming the array
    that is missing or does not fit (``kf_<name>``)."""
    if "row_of" in arrays:
        raise ValueError("kf_row_of: the saved filter holds its posterior in information form; load it with "
                         "kalman_storage='information'")
    got = {}
    for name, cur in like._asdict().items():
        if name not in arrays:
            raise ValueError(f"kf_{name}: missing from the saved learner (not an entry-indexed filter?)")
        arr = np.asarray(arrays[name])
        if name == "sc" and len(ES_FIELDS) - 2 <= len(arr) < len(ES_FIELDS):
            # saved before `packed` (square blocks: 0) or before `held` (set by the compaction below)
            arr = np.append(arr, np.zeros(len(ES_FIELDS) - len(arr)))
        if name != "pool" and arr.shape != cur.shape:
            raise ValueError(f"kf_{name}: saved shape {arr.shape} does not match configured {cur.shape}")
        got[name] = arr.astype(cur.dtype).copy()
    packed = got["sc"][_PACKED] > 0
    used = int(got["sc"][_USED])
    caps = got["block_cap"].astype(np.int64)
    ends = got["block_at"] + (caps * (caps + 1) // 2 if packed else caps ** 2)
    if used > got["pool"].shape[0] or ends.max(initial=0) > used or (got["block_len"] > got["block_cap"]).any():
        raise ValueError(f"kf_pool: {got['pool'].shape[0]} values, shorter than its blocks need")
    f = EntryFilterArrays(**got)
    if not packed:
        f = _packed(f)
    return ef_compacted(f, max(2 * _live(f) + packed_size(like.slot_of.shape[1]), like.pool.shape[0]))


def _packed(f: EntryFilterArrays) -> EntryFilterArrays:
    """A filter saved with square blocks (cap × cap, lower triangle used), its blocks packed."""
    pool = f.pool.copy()
    for s in np.flatnonzero(f.block_at >= 0):
        at, cap, n = int(f.block_at[s]), int(f.block_cap[s]), int(f.block_len[s])
        square = f.pool[at: at + cap * cap].reshape(cap, cap)
        pool[at: at + packed_size(n)] = square[:n, :n][np.tril_indices(n)]
    sc = f.sc.copy()
    sc[_PACKED] = 1.0
    return f._replace(pool=pool, block_cap=f.block_len.astype(f.block_cap.dtype), sc=sc)


def reward_filter(cfg: "LearnerConfig", width: int, kernels: str) -> "EntryFilter | EntryInfoFilter | RewardFilter":
    """A learner's §4.2.2 filter over its Q entries (``width`` per state: the prefixes of a
    sequential robot, the own actions of an independent one), held as ``cfg.filter_storage``
    says, or, ``kalman_index="state"``, over the world states."""
    if cfg.kalman_index == "entry" and cfg.filter_storage(width) == "information":
        from learning.learners.entry_info import EntryInfoFilter

        return EntryInfoFilter(cfg.n_states, width, mu0=cfg.kalman_mu0, var0=cfg.kalman_var0,
                               window=cfg.kalman_window, min_var=cfg.kalman_min_var, kernels=kernels,
                               dtype=cfg.kalman_dtype)
    if cfg.kalman_index == "entry":
        return EntryFilter(cfg.n_states, width, mu0=cfg.kalman_mu0, var0=cfg.kalman_var0, window=cfg.kalman_window,
                           min_var=cfg.kalman_min_var, change_var=cfg.kalman_change_var,
                           cut=cfg.kalman_across_states == "cut", kernels=kernels, dtype=cfg.kalman_dtype)
    from learning.learners.kalman import RewardFilter

    return RewardFilter(cfg.n_states, mu0=cfg.kalman_mu0, var0=cfg.kalman_var0, window=cfg.kalman_window,
                        min_var=cfg.kalman_min_var, kernels=kernels)


def filtered(f: "EntryFilter | EntryInfoFilter | RewardFilter | None", state: int, code: int, reward: float) -> float:
    """The reward a learner's Q update uses for its entry (state, code): r̂ of that entry, of
    the state (the literal index), or the global reward itself (no filter)."""
    if isinstance(f, EntryIndexedFilter):
        return f.update(state, code, reward)
    return f.update(state, reward) if f is not None else float(reward)
