"""The state-indexed reward filter's state as arrays (`learning.learners.kalman`): one layout
that the compiled kernels (`learning.compiled.kalman`) and the plain ones
(`learning.learners.plain`) both work on."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["FilterArrays", "new_filter", "SC_FIELDS", "MAX_PENDING"]

SC_FIELDS = ("t", "mu0", "var0", "window", "min_var", "prev_g", "prev_node", "n_nodes", "mu", "var", "pending")
(_T, _MU0, _VAR0, _WIN, _MINVAR, _PREVG, _PREVN, _NN, _MU, _VAR, _KP) = range(len(SC_FIELDS))
MAX_PENDING = 64


class FilterArrays(NamedTuple):
    """A filter's whole state. ``sigma`` is Σ0 over the first n_nodes visited states and
    ``pending`` holds the not yet folded downdate vectors w_l (one per row)."""

    node_of: np.ndarray   # int32[|S|]: state → row in sigma, −1 if never seen
    sigma: np.ndarray     # float64[cap, cap]
    pending: np.ndarray   # float64[MAX_PENDING, cap]
    r_hat: np.ndarray     # float64[cap]
    history: np.ndarray   # float64[window]: ring of the latest b̂ values
    sc: np.ndarray        # float64 scalars, see SC_FIELDS


def new_filter(n_states: int, capacity: int, mu0: float, var0: float, window: int, min_var: float) -> FilterArrays:
    """A fresh filter with room for ``capacity`` visited states."""
    sc = np.zeros(len(SC_FIELDS), dtype=np.float64)
    sc[_MU0], sc[_VAR0], sc[_WIN], sc[_MINVAR] = mu0, var0, window, min_var
    sc[_MU], sc[_VAR] = mu0, var0
    sc[_PREVN] = -1
    return FilterArrays(np.full(n_states, -1, dtype=np.int32), np.zeros((capacity, capacity)),
                        np.zeros((MAX_PENDING, capacity)), np.zeros(capacity), np.zeros(window), sc)
