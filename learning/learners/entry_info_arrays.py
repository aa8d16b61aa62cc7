"""The entry-indexed reward filter in information form (`learning.learners.entry_info`) as arrays:
one layout that the compiled kernels (`learning.compiled.entry_info`) and the plain ones
(`learning.learners.plain`) both work on, so a filter moves between the two unchanged.

Every array is blank when it is zeros (an index is stored plus one, Λ's diagonal less its 1),
so room made for rows and chunks not yet used is memory the system has not handed over."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from learning.learners.pages import sparse_zeros

__all__ = ["EntryInfoArrays", "new_entry_info", "EI_FIELDS", "CHUNK", "MAX_WIDTH"]

EI_FIELDS = ("t", "mu0", "var0", "min_var", "mu", "var", "prev_g", "prev_state", "prev_slot", "rows", "chunks",
             "tol", "solves", "iterations", "unconverged")
(_T, _MU0, _VAR0, _MINVAR, _MU, _VAR, _PREVG, _PREVS, _PREVK, _ROWS, _CHUNKS, _TOL, _SOLVES, _ITERS,
 _UNCONVERGED) = range(len(EI_FIELDS))
CHUNK = 32  # edges per chunk of a row's edge list
MAX_WIDTH = 32_767  # entries per state a slot (int16) can index; a pair i << 16 | j then fits an int32


class EntryInfoArrays(NamedTuple):
    """One robot's filter. A visited state has a row: its entries' slots in the order first
    seen, the posterior mean ``x``, the information vector ``eta`` and Λ's diagonal less 1
    (``degree``: the weights at the slot) by slot, and its edges (slot pairs i < j, stored as
    i << 16 | j, with the summed weight of the differences observed between them), kept in
    chunks of `CHUNK` linked from ``first`` to ``last``. Chunk 0 is never used (0: none)."""

    row_of: np.ndarray     # int32[|S|]: state → row + 1, 0 if never visited
    slot_of: np.ndarray    # int16[rows, width]: entry code → slot + 1, 0 if never seen
    slot_code: np.ndarray  # int16[rows, width]: slot → entry code
    n_slots: np.ndarray    # int32[rows]
    x: np.ndarray          # float64[rows, width]: r̂ by slot (Λ x = η)
    eta: np.ndarray        # float64[rows, width]
    degree: np.ndarray     # float64[rows, width]: Λ's diagonal − 1, the weights of the slot's edges
    first: np.ndarray      # int32[rows]: the row's first chunk, 0 if it has no edge
    last: np.ndarray       # int32[rows]
    n_edges: np.ndarray    # int32[rows]
    next_chunk: np.ndarray  # int32[chunks]: 0 after a row's last
    pair: np.ndarray       # int32[chunks, CHUNK]: an edge's slots i < j as i << 16 | j
    weight: np.ndarray     # float64 or float32 [chunks, CHUNK]
    work: np.ndarray       # float64[5, width]: the solver's vectors (r, z, p, q and Λ's diagonal)
    history: np.ndarray    # float64[window]: ring of the latest b̂
    counted: np.ndarray    # float64[window]: 1 where the increment into that b̂ is a sample of z
    sc: np.ndarray         # float64 scalars, see EI_FIELDS


def blank_rows(rows: int, width: int) -> dict[str, np.ndarray]:
    """The per-row arrays for ``rows`` rows, blank."""
    return {"slot_of": sparse_zeros((rows, width), np.int16), "slot_code": sparse_zeros((rows, width), np.int16),
            "n_slots": sparse_zeros(rows, np.int32), "x": sparse_zeros((rows, width)),
            "eta": sparse_zeros((rows, width)), "degree": sparse_zeros((rows, width)),
            "first": sparse_zeros(rows, np.int32), "last": sparse_zeros(rows, np.int32),
            "n_edges": sparse_zeros(rows, np.int32)}


def blank_chunks(chunks: int, dtype: str) -> dict[str, np.ndarray]:
    """The per-chunk arrays for ``chunks`` chunks, blank, the weights held as ``dtype``."""
    return {"next_chunk": np.zeros(chunks, np.int32), "pair": np.zeros((chunks, CHUNK), np.int32),
            "weight": np.zeros((chunks, CHUNK), dtype=dtype)}


def new_entry_info(n_states: int, width: int, mu0: float, var0: float, window: int, min_var: float,
                   tol: float = 1e-10, rows: int = 16, chunks: int = 64, dtype: str = "float64") -> EntryInfoArrays:
    """A fresh filter over ``n_states`` × ``width`` entries with room for ``rows`` visited states
    and ``chunks`` − 1 chunks of edges; ``tol``: the solver's residual, relative to ‖η‖;
    ``dtype``: what the edges' weights are held as."""
    if width > MAX_WIDTH:
        raise ValueError(f"width: the information form indexes at most {MAX_WIDTH} entries per state, got {width}")
    sc = np.zeros(len(EI_FIELDS))
    sc[_MU0], sc[_VAR0], sc[_MINVAR], sc[_TOL] = mu0, var0, min_var, tol
    sc[_MU], sc[_VAR] = mu0, max(var0, min_var)
    sc[_PREVS] = sc[_PREVK] = -1
    sc[_CHUNKS] = 1  # chunk 0 stands for none
    return EntryInfoArrays(row_of=sparse_zeros(n_states, np.int32), **blank_rows(rows, width),
                           **blank_chunks(max(chunks, 2), dtype), work=np.zeros((5, width)),
                           history=np.zeros(window), counted=np.ones(window), sc=sc)
