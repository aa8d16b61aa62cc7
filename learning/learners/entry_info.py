"""The entry-indexed reward filter (`learning.learners.entry_filter`, ``cut``) held in information
form: the same posterior, in memory that grows with the pushes observed rather than with the
square of the entries tried.

With ``cut``, the observations in a state are differences y = r(i) − r(j) + v between the
entries of consecutive steps (Var v = σ² at that step), and the very first step's y = r(i) + v
(Var 1 + σ²). From the prior N(0, I) the posterior of a state's entries is N(Λ⁻¹η, Λ⁻¹) with

    Λ = I + Σ_t w_t h_t h_tᵀ,  η = Σ_t w_t y_t h_t,  w_t = 1 / Var v_t,  h_t = e_i − e_j (or e_i):

the identity plus a weighted graph Laplacian, whose edges are the pairs of entries observed
one after the other. The covariance form keeps Λ⁻¹, dense over the k entries tried in a state
(k(k+1)/2 values: ≈ 2 MiB for the fifth of five robots, k ≤ 720); this form keeps Λ's
diagonal, its edges (a pair observed again adds to its weight) and η, and after each
observation solves Λx = η for the state's r̂ by conjugate gradients preconditioned with Λ's
diagonal, from the last x, to a residual of ``tol``·‖η‖ (10⁻¹⁰ by default). So r̂ is the
covariance form's to the solver's tolerance, not to its rounding; a step costs a few tens of
passes over the state's edges instead of one over its k² covariances. The tests hold it
against a dense filterpy filter of the same model.
"""

from __future__ import annotations

import numpy as np

from learning.learners.entry_info_arrays import (_CHUNKS, _ITERS, _MU, _ROWS, _SOLVES, _T, _UNCONVERGED, _VAR,
                                                 CHUNK, EntryInfoArrays, blank_chunks, blank_rows, new_entry_info)
from learning.learners.entry_indexed import EntryIndexedFilter
from learning.learners.kernels import load_kernels
from learning.learners.plain import ei_needs_room
from learning.learners.noise import check_noise_settings

__all__ = ["EntryInfoFilter", "EntryInfoArrays", "new_entry_info", "ei_copy", "ei_grown", "ei_to_arrays",
           "ei_from_arrays", "ei_nbytes"]


# Room for 2²⁰ chunks (33.5 M edges) from the start, in zeros the system hands over page by page as
# chunks fill, as the rows are: a pool grown by copying held the old and the new pool at once, and
# at five robots each growth stepped the peak up by 20-25 MiB. Reserved, not held: 260 MiB of
# address space per filter (float32 weights), of which only the chunks in use are resident.
FIRST_CHUNKS = 1 << 20
_BY_ROW = tuple(blank_rows(1, 1))  # sized by rows; _BY_CHUNK by chunks; the rest fixed
_BY_CHUNK = tuple(blank_chunks(1, "float64"))
_FIXED = ("row_of", "work", "history", "counted", "sc")


def _with_room(f: EntryInfoArrays, rows: int, chunks: int, fresh: bool = False) -> EntryInfoArrays:
    """The same filter with room for ``rows`` rows and ``chunks`` chunks (at least those in use):
    the arrays whose size changes (all, if ``fresh``) are new, blank beyond what they take over."""
    out = f._asdict()
    for names, size, used, make in ((_BY_ROW, rows, int(f.sc[_ROWS]), lambda: blank_rows(rows, f.slot_of.shape[1])),
                                    (_BY_CHUNK, chunks, int(f.sc[_CHUNKS]),
                                     lambda: blank_chunks(chunks, f.weight.dtype.name))):
        if size == out[names[0]].shape[0] and not fresh:
            continue  # kept as it is: no blank is made for it (the chunk pool's is a 2²⁰-chunk reservation)
        blank = make()
        for name in names:
            blank[name][:used] = out[name][:used]
            out[name] = blank[name]
    return EntryInfoArrays(**out)


def ei_copy(f: EntryInfoArrays) -> EntryInfoArrays:
    """A copy with the same room, in fresh zeros: only the rows and chunks in use are written (a
    plain copy would write every blank row too)."""
    copied = _with_room(f, f.n_slots.shape[0], f.next_chunk.shape[0], fresh=True)
    return copied._replace(**{name: getattr(f, name).copy() for name in _FIXED})


def ei_grown(f: EntryInfoArrays) -> EntryInfoArrays:
    """The filter with room for its next step: rows and chunks half as many again where full."""
    rows, chunks = f.n_slots.shape[0], f.next_chunk.shape[0]
    if int(f.sc[_ROWS]) >= rows:
        rows += rows // 2 + 1
    if int(f.sc[_CHUNKS]) >= chunks:
        chunks += chunks // 2 + 1
    return _with_room(f, rows, chunks)


def ei_nbytes(f: EntryInfoArrays) -> int:
    """Bytes a filter holds, counting its rows and chunks as far as they are used."""
    total = 0
    for name, arr in f._asdict().items():
        if name in _BY_CHUNK:
            total += arr.nbytes * int(f.sc[_CHUNKS]) // arr.shape[0]
        elif name in _BY_ROW:
            total += arr.nbytes * int(f.sc[_ROWS]) // arr.shape[0]
        else:
            total += arr.nbytes
    return total


def ei_to_arrays(f: EntryInfoArrays) -> dict[str, np.ndarray]:
    """Named copies of the filter's arrays, cut to the rows and chunks in use (the solver's
    scratch vectors are no part of it)."""
    rows, chunks = int(f.sc[_ROWS]), int(f.sc[_CHUNKS])
    out = {}
    for name, arr in f._asdict().items():
        if name != "work":
            out[name] = (arr[:rows] if name in _BY_ROW else arr[:chunks] if name in _BY_CHUNK else arr).copy()
    return out


def ei_from_arrays(arrays: dict[str, np.ndarray], like: EntryInfoArrays) -> EntryInfoArrays:
    """Inverse of `ei_to_arrays` for a filter shaped like ``like``; ValueError naming the array
    that is missing or does not fit (``kf_<name>``)."""
    if "block_at" in arrays:
        raise ValueError("kf_block_at: the saved filter holds its posterior in covariance form; load it with "
                         "kalman_storage='covariance'")
    got = {}
    sizes = {_BY_ROW: -1, _BY_CHUNK: -1}
    for name, cur in like._asdict().items():
        if name == "work":
            got[name] = np.zeros_like(cur)
            continue
        if name not in arrays:
            raise ValueError(f"kf_{name}: missing from the saved learner (not an information-form entry filter?)")
        arr = np.asarray(arrays[name])
        group = _BY_ROW if name in _BY_ROW else _BY_CHUNK if name in _BY_CHUNK else None
        if group is None:
            fits = arr.shape == cur.shape
        else:
            sizes[group] = arr.shape[0] if sizes[group] < 0 else sizes[group]
            fits = arr.ndim == cur.ndim and arr.shape[1:] == cur.shape[1:] and arr.shape[0] == sizes[group]
        if not fits:
            raise ValueError(f"kf_{name}: saved shape {arr.shape} does not match the configured filter")
        got[name] = arr.astype(cur.dtype).copy()
    f = EntryInfoArrays(**got)
    _check_links(f, sizes[_BY_ROW], sizes[_BY_CHUNK])
    f = _with_room(f, max(like.n_slots.shape[0], sizes[_BY_ROW]), max(like.next_chunk.shape[0], sizes[_BY_CHUNK]))
    return ei_grown(f) if ei_needs_room(f) else f


def _check_links(f: EntryInfoArrays, rows: int, chunks: int) -> None:
    """ValueError naming the array whose indices point outside the filter (a damaged file would
    otherwise send the compiled solver outside its arrays)."""
    if int(f.sc[_ROWS]) > rows or int(f.sc[_CHUNKS]) > chunks:
        raise ValueError(f"kf_sc: {int(f.sc[_ROWS])} rows and {int(f.sc[_CHUNKS])} chunks in use, "
                         f"more than the {rows} and {chunks} saved")
    width = f.slot_of.shape[1]
    checks = {
        "row_of": ((f.row_of >= 0) & (f.row_of <= rows)).all(),
        "n_slots": ((f.n_slots >= 0) & (f.n_slots <= width)).all(),
        "slot_of": ((f.slot_of >= 0) & (f.slot_of <= f.n_slots[:, None])).all(),
        "next_chunk": ((f.next_chunk >= 0) & (f.next_chunk < chunks)).all(),
        "first": ((f.first >= 0) & (f.first < chunks) & (f.last >= 0) & (f.last < chunks)).all(),
        "n_edges": ((f.n_edges >= 0) & (f.n_edges <= CHUNK * chunks)).all(),
        "slot_code": ((f.slot_code >= 0) & (f.slot_code < width)).all(),
    }
    for name, fine in checks.items():
        if not fine:
            raise ValueError(f"kf_{name}: indices outside the saved filter (a damaged file?)")
    for row in range(rows):  # each row's chain holds its edges, each joining two of its own slots
        c, left, n = int(f.first[row]), int(f.n_edges[row]), int(f.n_slots[row])
        while c > 0 and left > 0:
            pairs = f.pair[c, :min(left, CHUNK)].astype(np.int64)
            low, high = pairs >> 16, pairs & 0xFFFF
            if not ((low < high) & (high < n)).all():
                raise ValueError("kf_pair: an edge joins slots outside its row (a damaged file?)")
            left -= CHUNK
            c = int(f.next_chunk[c])
        if left > 0:
            raise ValueError("kf_n_edges: a row's chain of chunks is shorter than its edges (a damaged file?)")


class EntryInfoFilter(EntryIndexedFilter):
    """One robot's entry-indexed reward filter in information form, with the thesis's defaults
    (σ² = 0.1, μ = 0, n = 201); the model is `EntryFilter`'s with ``cut``."""

    T, MU, VAR = _T, _MU, _VAR
    NEEDS_ROOM, STEP = "ei_needs_room", "ei_step"

    def __init__(self, n_states: int, width: int, *, mu0: float = 0.0, var0: float = 0.1, window: int = 201,
                 min_var: float = 1e-9, tol: float = 1e-10, kernels: str = "compiled", dtype: str = "float64") -> None:
        """``tol``: the solver's residual, relative to ‖η‖; ``dtype``: what the edges' weights are
        held as (float32: Λ to float32's precision, a third less memory per edge)."""
        if n_states <= 0 or width <= 0:
            raise ValueError(f"n_states, width: must be > 0, got {n_states}, {width}")
        check_noise_settings(window, var0, min_var)
        if not 0 < tol < 1:
            raise ValueError(f"tol: the solver's relative residual must be in (0, 1), got {tol}")
        if dtype not in ("float64", "float32"):
            raise ValueError(f"dtype: {dtype!r} is not float64 or float32")
        # a row for every state: zeros the system hands over page by page as states are visited,
        # so the rows never move (no copy of them while both exist) and cost what was visited
        self.f = new_entry_info(n_states, width, mu0, var0, window, min_var, tol, rows=n_states,
                                chunks=FIRST_CHUNKS, dtype=dtype)
        self.ops = load_kernels(kernels)

    @property
    def n_states(self) -> int:
        return int(self.f.row_of.shape[0])

    @property
    def n_visited(self) -> int:
        return int(self.f.n_slots.sum())

    @property
    def nbytes(self) -> int:
        return ei_nbytes(self.f)

    @property
    def solver(self) -> dict[str, float]:
        """How the solves went: their number, iterations per solve, and how many stopped unconverged."""
        sc = self.f.sc
        solves = int(sc[_SOLVES])
        return {"solves": solves, "iterations_per_solve": float(sc[_ITERS]) / solves if solves else 0.0,
                "unconverged": int(sc[_UNCONVERGED])}

    def grown(self, f: EntryInfoArrays) -> EntryInfoArrays:
        return ei_grown(f)

    def to_arrays(self) -> dict[str, np.ndarray]:
        return ei_to_arrays(self.f)

    def from_arrays(self, arrays: dict[str, np.ndarray]) -> EntryInfoArrays:
        return ei_from_arrays(arrays, self.f)

    def estimate(self, state: int, code: int) -> float:
        row = int(self.f.row_of[state]) - 1
        slot = int(self.f.slot_of[row, code]) - 1 if row >= 0 else -1
        return float(self.f.x[row, slot]) if slot >= 0 else 0.0

    def precision(self, state: int) -> tuple[np.ndarray, np.ndarray]:
        """(entry codes, Λ) of the entries of ``state`` seen so far."""
        f = self.f
        row = int(f.row_of[state]) - 1
        n = int(f.n_slots[row]) if row >= 0 else 0
        if n == 0:
            return np.zeros(0, dtype=np.int32), np.zeros((0, 0))
        lam = np.diag(1.0 + f.degree[row, :n])
        c, left = int(f.first[row]), int(f.n_edges[row])
        while c > 0:
            for e in range(min(left, CHUNK)):
                a, b = int(f.pair[c, e]) >> 16, int(f.pair[c, e]) & 0xFFFF
                lam[a, b] = lam[b, a] = -float(f.weight[c, e])
            left -= CHUNK
            c = int(f.next_chunk[c])
        return f.slot_code[row, :n].astype(np.int32), lam

    def covariance(self, state: int) -> tuple[np.ndarray, np.ndarray]:
        """(entry codes, posterior covariance Λ⁻¹) of the entries of ``state`` seen so far."""
        codes, lam = self.precision(state)
        return codes, np.linalg.inv(lam) if len(codes) else lam
