"""The learners' arithmetic in plain Python and numpy: what a robot process runs, with no
compiler loaded (docs/architecture.md §6). It is the arithmetic of `learning.compiled` in the
same order on the same numbers, so the same seed gives the same draws, tables and filters on
either side; tests hold the two equal, function by function and round by round. The filters'
steps have one source, this one, which `learning.compiled` compiles as it stands; only their
rank-1 updates, the information form's solver, the noise estimate and the draws are written
twice, vectorised here and as loops there.

Scalars are worked on as Python floats with `math` (the C library's exp, the compiled side's
too), sums are taken left to right (`numpy.cumsum`, never a pairwise or compensated sum), and
the arrays' layouts are the compiled side's (`EntryFilterArrays`, `FilterArrays`, the
xoshiro256** state), so a learner's arrays move between the two unchanged.
"""

from __future__ import annotations

import math

import numpy as np

from learning.learners.joint import untaken_action
from learning.learners.entry_filter_arrays import (_CHANGE, _CUT, _MINVAR, _MU, _MU0, _PREVG, _PREVK, _PREVS, _PREVV,
                                                   _T, _USED, _VAR, _VAR0, _HELD, FIRST_CAP, EntryFilterArrays)
from learning.learners.entry_info_arrays import (_CHUNKS as _ICHUNKS, _ITERS as _IITERS, _MINVAR as _IMINVAR,
                                                 _MU as _IMU, _MU0 as _IMU0, _PREVG as _IPREVG, _PREVK as _IPREVK,
                                                 _PREVS as _IPREVS, _ROWS as _IROWS, _SOLVES as _ISOLVES,
                                                 _T as _IT, _TOL as _ITOL, _UNCONVERGED as _IUNCONV,
                                                 _VAR as _IVAR, _VAR0 as _IVAR0, CHUNK, EntryInfoArrays)
from learning.learners.filter_arrays import (_KP, _MINVAR as _KMINVAR, _MU as _KMU, _MU0 as _KMU0, _NN, _PREVG as _KPREVG,
                                             _PREVN, _T as _KT, _VAR as _KVAR, _VAR0 as _KVAR0, _WIN, MAX_PENDING,
                                             FilterArrays)

__all__ = ["uniform", "randint", "boltzmann_index", "greedy_index", "q_update", "glie_probability", "iql_select",
           "sqkf_select", "teamq_select", "noise_parameters", "ef_needs_room", "ef_step",
           "ei_needs_room", "ei_step", "kf_needs_room", "kf_step", "kf_flush", "kf_run"]

_M64 = (1 << 64) - 1
_LIMITS: dict[int, int] = {}


def _next(st: np.ndarray) -> int:
    """xoshiro256** (`kernels.rng.next_u64`) on the same uint64[4] state, in Python integers."""
    s0, s1, s2, s3 = st.tolist()  # one call into numpy each way, not one per word: cold, each call costs
    x = (s1 * 5) & _M64
    result = ((((x << 7) | (x >> 57)) & _M64) * 9) & _M64
    t = (s1 << 17) & _M64
    s2 ^= s0
    s3 ^= s1
    s1 ^= s2
    s0 ^= s3
    s2 ^= t
    s3 = ((s3 << 45) | (s3 >> 19)) & _M64
    st[:] = (s0, s1, s2, s3)
    return result


def uniform(st: np.ndarray) -> float:
    """A double in [0, 1) with 53 random bits."""
    return float(_next(st) >> 11) * (1.0 / 9007199254740992.0)


def randint(st: np.ndarray, n: int) -> int:
    """An integer in [0, n), by rejection so that every value is equally likely."""
    limit = _LIMITS.get(n)
    if limit is None:
        limit = _LIMITS[n] = _M64 - (_M64 % n)
    while True:
        x = _next(st)
        if x < limit:
            return x % n


def boltzmann_index(values: np.ndarray, tau: float, st: np.ndarray) -> int:
    """Draw i with P(i) ∝ exp(values[i] / τ) (eq 3.6 / eq 4.1), overflow-safe. The differences
    from the maximum are taken in the row's own precision, as the compiled kernel takes them."""
    if values.dtype == np.float64:  # Python floats are doubles: the same differences, with no ufunc to dispatch
        row = values.tolist()
        top = max(row)
        weights = [math.exp((v - top) / tau) for v in row]
    else:
        weights = [math.exp(d / tau) for d in (values - values.max()).tolist()]
    total = 0.0
    for w in weights:
        total += w
    u = uniform(st) * total
    acc = 0.0
    for i, w in enumerate(weights):
        acc += w
        if u < acc:
            return i
    return len(weights) - 1


def greedy_index(values: list[float], st: np.ndarray) -> int:
    """argmax with ties broken uniformly at random (reservoir sampling, one draw per tie)."""
    best, vmax, ties = 0, values[0], 1
    for i in range(1, len(values)):
        v = values[i]
        if v > vmax:
            vmax, best, ties = v, i, 1
        elif v == vmax:
            ties += 1
            if randint(st, ties) == 0:
                best = i
    return best


def q_update(table: np.ndarray, s: int, a: int, reward: float, s_next: int, eta: float, beta: float,
             terminal: bool) -> None:
    """Eq 3.7 / eq 4.2: Q ← (1 − η)Q + η(r + β·max Q(s′, ·)); no bootstrap past the goal."""
    target = reward
    if not terminal:
        target += beta * max(table[s_next].tolist())  # exact in any precision: a maximum does no arithmetic
    table[s, a] = (1.0 - eta) * float(table[s, a]) + eta * target


def glie_probability(visits: int, c_r: float, p_threshold: float) -> float:
    """Eq 3.19: P_random = c_r / n(s) while that exceeds P_threshold, else P_threshold."""
    p = c_r / visits if visits > 0 else 1.0
    return p if p > p_threshold else p_threshold


def iql_select(table: np.ndarray, s: int, tau: float, p_random: float, st: np.ndarray) -> int:
    """With probability p_random a uniform action, otherwise a draw from eq 3.6."""
    if uniform(st) < p_random:
        return randint(st, table.shape[1])
    return boltzmann_index(table[s], tau, st)


def sqkf_select(table: np.ndarray, s: int, code: int, taken: int, position: int, n_actions: int, tau: float,
                st: np.ndarray) -> int:
    """Eq 4.1 over the untaken actions, using Q_i(s, prefix, a)."""
    k = n_actions - position
    return untaken_action(taken, boltzmann_index(table[s, code * k: code * k + k].astype(np.float64), tau, st),
                          n_actions)


def teamq_select(table: np.ndarray, visits: np.ndarray, s: int, c_r: float, p_threshold: float,
                 st: np.ndarray) -> int:
    """Count the visit to s, then a random joint action with P_random (eq 3.19), else greedy."""
    visits[s] += 1
    if uniform(st) < glie_probability(int(visits[s]), c_r, p_threshold):
        return randint(st, table.shape[1])
    return greedy_index(table[s].tolist(), st)


# -- the noise process of §4.2.2.3 ------------------------------------------------------
def noise_parameters(history: np.ndarray, t: int, mu0: float, var0: float, min_var: float,
                     counted: np.ndarray) -> tuple[float, float]:
    """μ and σ² for step ``t`` from the ring of the last n values of b̂ (as the compiled
    `noise_parameters`: the increments in age order, those ``counted`` marks if it is a ring)."""
    n = history.shape[0]
    if t < n:
        return mu0, max(var0, min_var)
    start = t % n
    ordered = np.concatenate((history[start:], history[:start])) if start else history
    inc = ordered[1:] - ordered[:-1]
    if counted.shape[0] == n:
        keep = np.concatenate((counted[start + 1:], counted[:start])) if start else counted[1:]
        inc = inc[keep > 0]
    count = inc.shape[0]
    if count < 2:
        return mu0, max(var0, min_var)
    mu = float(np.cumsum(inc)[-1]) / count
    dev = inc - mu
    return mu, max(float(np.cumsum(dev * dev)[-1]) / count, min_var)


# -- the entry-indexed filter (`learning.learners.entry_filter`) -------------------------
def ef_needs_room(f: EntryFilterArrays) -> bool:
    """Could the next step need more pool than is left, or do the blocks left behind when
    theirs grew take more than half as much as the blocks? (The caller then compacts or grows it.)"""
    room = f.slot_of.shape[1] * (f.slot_of.shape[1] + 1) // 2
    used, held = int(f.sc[_USED]), int(f.sc[_HELD])
    return used + room > f.pool.shape[0] or used - held > held // 2 + room


def _ef_slot(f: EntryFilterArrays, s: int, code: int) -> int:
    """The entry's slot in state s's block, made (prior mean 0, variance 1) if new. A block is
    its lower triangle packed row by row (row a from a(a+1)/2), so a bigger block is the old
    one copied as it is, with room for half as many rows again."""
    k = int(f.slot_of[s, code])
    if k >= 0:
        return k
    width = f.slot_of.shape[1]
    cap, n = int(f.block_cap[s]), int(f.block_len[s])
    if f.block_at[s] < 0 or n == cap:  # a first block, or a bigger one; the old one is left for `ef_compacted`
        new_cap = min(width, FIRST_CAP) if cap == 0 else min(width, cap + max(cap // 2, FIRST_CAP))
        at, old, size = int(f.sc[_USED]), int(f.block_at[s]), new_cap * (new_cap + 1) // 2
        f.pool[at: at + size] = 0.0
        if n > 0:
            f.pool[at: at + n * (n + 1) // 2] = f.pool[old: old + n * (n + 1) // 2]
        f.block_at[s] = at
        f.block_cap[s] = new_cap
        f.sc[_USED] = at + size
        f.sc[_HELD] += size - cap * (cap + 1) // 2
    at = int(f.block_at[s])
    f.pool[at + n * (n + 1) // 2 + n] = 1.0
    f.slot_of[s, code] = n
    f.slot_code[s, n] = code
    f.r_hat[s, code] = 0.0
    f.block_len[s] = n + 1
    return n


def _ef_measure(f: EntryFilterArrays, s: int, i: int, j: int, y: float, noise: float) -> None:
    """Scalar update of state s's block for y = r(i) − r(j) + v (j < 0: y = r(i) + v), Var v = noise."""
    at, n = int(f.block_at[s]), int(f.block_len[s])
    packed = f.pool[at: at + n * (n + 1) // 2]
    rows, cols = _packed_index(n)
    codes = f.slot_code[s, :n]
    r_hat = f.r_hat[s]
    u = packed[_column(n, i)].astype(np.float64)  # Σ[m, i] for every m, from the lower triangle
    if j >= 0:
        u -= packed[_column(n, j)]
        ui, uj = u[i], u[j]
        var = float(ui) - float(uj) + noise
        innov = y - (float(r_hat[codes[i]]) - float(r_hat[codes[j]]))
    else:
        var = float(u[i]) + noise
        innov = y - float(r_hat[codes[i]])
    gain, inv = innov / var, 1.0 / var
    r_hat[codes] += u * gain
    # the rank-1 downdate of the lower triangle, each element as the compiled loop computes it
    packed -= (u * inv)[rows] * u[cols]


_PACKED_INDEX: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def _packed_index(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Row and column of each element of an n × n lower triangle packed row by row."""
    got = _PACKED_INDEX.get(n)
    if got is None:
        got = _PACKED_INDEX[n] = np.tril_indices(n)
    return got


def _column(n: int, i: int) -> np.ndarray:
    """Where column i of a packed n × n symmetric matrix lies: (i, m) in row i for m ≤ i,
    (m, i) in row m below."""
    m = np.arange(n)
    return np.where(m <= i, i * (i + 1) // 2 + m, m * (m + 1) // 2 + i)


def ef_step(f: EntryFilterArrays, s: int, code: int, g: float) -> float:
    """Feed the global reward ``g`` of the step taken in entry (s, code); returns r̂(s, code).
    The caller has made room (`ef_needs_room`)."""
    sc = f.sc
    t = int(sc[_T])
    mu, var = noise_parameters(f.history, t, float(sc[_MU0]), float(sc[_VAR0]), float(sc[_MINVAR]), f.counted)
    sc[_MU], sc[_VAR] = mu, var
    k = _ef_slot(f, s, code)
    prev_s, prev_k = int(sc[_PREVS]), int(sc[_PREVK])
    window = f.history.shape[0]
    cut = float(sc[_CUT]) > 0
    f.counted[t % window] = 0.0 if cut and prev_s != s else 1.0
    if t == 0:
        _ef_measure(f, s, k, -1, g - mu, 1.0 + var)
    elif prev_s != s:
        if not cut:
            _ef_measure(f, s, k, -1, g - float(sc[_PREVG]) + float(f.r_hat[prev_s, f.slot_code[prev_s, prev_k]]) - mu,
                        float(sc[_PREVV]) + var + float(sc[_CHANGE]))
    elif prev_k != k:
        _ef_measure(f, s, k, prev_k, g - float(sc[_PREVG]) - mu, var)
    r = float(f.r_hat[s, code])
    f.history[t % window] = g - r
    sc[_PREVV] = f.pool[int(f.block_at[s]) + k * (k + 1) // 2 + k]  # Var(b) = Var(r(e_t)) once b is pinned
    sc[_T] = t + 1
    sc[_PREVG] = g
    sc[_PREVS] = s
    sc[_PREVK] = k
    return r


# -- the entry-indexed filter in information form (`learning.learners.entry_info`) -------
def ei_needs_room(f: EntryInfoArrays) -> bool:
    """Could the next step need a row or a chunk of edges more than there is room for?"""
    return int(f.sc[_IROWS]) >= f.n_slots.shape[0] or int(f.sc[_ICHUNKS]) >= f.next_chunk.shape[0]


def _ei_row(f: EntryInfoArrays, s: int) -> int:
    """State s's row, taken (no entry, no edge) at its first visit."""
    row = int(f.row_of[s]) - 1
    if row < 0:
        row = int(f.sc[_IROWS])
        f.sc[_IROWS] = row + 1
        f.row_of[s] = row + 1
    return row


def _ei_slot(f: EntryInfoArrays, row: int, code: int) -> int:
    """The entry's slot in its row, made (prior mean 0, variance 1: x 0, η 0, no weight) if new."""
    k = int(f.slot_of[row, code]) - 1
    if k < 0:
        k = int(f.n_slots[row])
        f.slot_of[row, code] = k + 1
        f.slot_code[row, k] = code
        f.n_slots[row] = k + 1
    return k


def _ei_add_edge(f: EntryInfoArrays, row: int, i: int, j: int, w: float) -> None:
    """Λ += w (e_i − e_j)(e_i − e_j)ᵀ: the weight joins the pair's edge, or a new one. Λ's
    diagonal takes what the stored weight took (the weights may be held as float32)."""
    a, b = (i, j) if i < j else (j, i)
    code = (a << 16) | b
    c, left = int(f.first[row]), int(f.n_edges[row])
    at = -1
    while c > 0 and at < 0:
        count = CHUNK if left > CHUNK else left
        for e in range(count):
            if f.pair[c, e] == code:
                at = e
                break
        if at < 0:
            left -= count
            c = int(f.next_chunk[c])
    if at < 0:
        m = int(f.n_edges[row])
        if m % CHUNK == 0:
            c = int(f.sc[_ICHUNKS])
            f.sc[_ICHUNKS] = c + 1
            if f.first[row] == 0:
                f.first[row] = c
            else:
                f.next_chunk[f.last[row]] = c
            f.last[row] = c
        c, at = int(f.last[row]), m % CHUNK
        f.pair[c, at] = code
        f.n_edges[row] = m + 1
    before = np.float64(f.weight[c, at])  # (numba's float() keeps a float32 a float32)
    f.weight[c, at] = before + w  # rounded once to the weights' dtype, on either side
    taken = np.float64(f.weight[c, at]) - before
    f.degree[row, a] += taken
    f.degree[row, b] += taken


def _ei_edges(f: EntryInfoArrays, row: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The row's edges as products to land, two per edge in list order: the slot each lands in,
    whose value it takes, and its weight. `np.bincount` adds them up slot by slot in that order,
    as the compiled solver's loops do."""
    m = int(f.n_edges[row])
    pairs, weight = np.empty(m, np.int64), np.empty(m)
    c, at = int(f.first[row]), 0
    while c > 0:
        count = min(CHUNK, m - at)
        pairs[at: at + count] = f.pair[c, :count]
        weight[at: at + count] = f.weight[c, :count]
        at += count
        c = int(f.next_chunk[c])
    ends = np.stack((pairs >> 16, pairs & 0xFFFF), axis=1)
    return ends.reshape(-1), ends[:, ::-1].reshape(-1), np.repeat(weight, 2)


def _ei_solve(f: EntryInfoArrays, row: int) -> None:
    """x ← Λ⁻¹η for the row, by conjugate gradients preconditioned with Λ's diagonal, from the
    last x, until ‖η − Λx‖ ≤ tol·‖η‖ (or 4n + 50 iterations, counted as unconverged). Λ's
    off-diagonal is −w at each edge: its products with a vector are summed per slot first."""
    n = int(f.n_slots[row])
    x, eta = f.x[row, :n], f.eta[row, :n]
    d = 1.0 + f.degree[row, :n]
    lands, others, weights = _ei_edges(f, row)
    r = (eta - d * x) + np.bincount(lands, weights=weights * x[others], minlength=n)  # r = η − Λx
    limit = float(f.sc[_ITOL]) * math.sqrt(float((eta * eta).cumsum()[-1]))
    z = r / d
    p = z.copy()
    rz, rn = float((r * z).cumsum()[-1]), float((r * r).cumsum()[-1])
    it, most = 0, 4 * n + 50
    while math.sqrt(rn) > limit and it < most:
        q = d * p - np.bincount(lands, weights=weights * p[others], minlength=n)
        pq = float((p * q).cumsum()[-1])
        if pq <= 0.0:
            break
        alpha = rz / pq
        x += alpha * p
        r -= alpha * q
        rn = float((r * r).cumsum()[-1])
        z = r / d
        rz2 = float((r * z).cumsum()[-1])
        beta = rz2 / rz
        rz = rz2
        p = z + beta * p
        it += 1
    f.sc[_ISOLVES] += 1
    f.sc[_IITERS] += it
    if math.sqrt(rn) > limit:
        f.sc[_IUNCONV] += 1


def ei_step(f: EntryInfoArrays, s: int, code: int, g: float) -> float:
    """Feed the global reward ``g`` of the step taken in entry (s, code); returns r̂(s, code).
    The caller has made room (`ei_needs_room`). The model is `ef_step`'s with ``cut``."""
    sc = f.sc
    t = int(sc[_IT])
    mu, var = noise_parameters(f.history, t, float(sc[_IMU0]), float(sc[_IVAR0]), float(sc[_IMINVAR]), f.counted)
    sc[_IMU], sc[_IVAR] = mu, var
    row = _ei_row(f, s)
    k = _ei_slot(f, row, code)
    prev_s, prev_k = int(sc[_IPREVS]), int(sc[_IPREVK])
    window = f.history.shape[0]
    f.counted[t % window] = 0.0 if prev_s != s else 1.0
    if t == 0:  # y = r(k) + v, Var v = 1 + σ² (b's prior and its noise)
        w = 1.0 / (1.0 + var)
        f.degree[row, k] += w
        f.eta[row, k] += w * (g - mu)
        _ei_solve(f, row)
    elif prev_s == s and prev_k != k:  # y = r(k) − r(prev_k) + v, Var v = σ²
        w = 1.0 / var
        y = g - float(sc[_IPREVG]) - mu
        _ei_add_edge(f, row, k, prev_k, w)
        f.eta[row, k] += w * y
        f.eta[row, prev_k] -= w * y
        _ei_solve(f, row)
    r = float(f.x[row, k])
    f.history[t % window] = g - r
    sc[_IT] = t + 1
    sc[_IPREVG] = g
    sc[_IPREVS] = s
    sc[_IPREVK] = k
    return r


# -- the state-indexed filter (`learning.learners.kalman`) --------------------------------
def kf_needs_room(f: FilterArrays, state: int) -> bool:
    return f.node_of[state] < 0 and int(f.sc[_NN]) >= f.sigma.shape[0]


def kf_flush(f: FilterArrays) -> None:
    """Fold the pending downdates into Σ0: Σ0 −= Σ_l w_l w_lᵀ, the terms added in order."""
    kp = int(f.sc[_KP])
    if kp == 0:
        return
    nn = int(f.sc[_NN])
    w = f.pending[:kp, :nn]
    prod = np.zeros((nn, nn))
    for row in w:
        prod += row[:, None] * row[None, :]
    f.sigma[:nn, :nn] -= prod
    f.sc[_KP] = 0


def _kf_measure(f: FilterArrays, nn: int, i: int, j: int, y: float, noise: float) -> None:
    """Scalar update for y = r(i) − r(j) + v (j < 0: y = r(i) + v), Var v = noise."""
    sigma, pending, r_hat = f.sigma, f.pending, f.r_hat
    kp = int(f.sc[_KP])
    u = sigma[i, :nn] - sigma[j, :nn] if j >= 0 else sigma[i, :nn].copy()
    for l in range(kp):
        wl = pending[l]
        c = float(wl[i]) - float(wl[j]) if j >= 0 else float(wl[i])
        if c != 0.0:
            u -= c * wl[:nn]
    if j >= 0:
        s = float(u[i]) - float(u[j]) + noise
        innov = y - (float(r_hat[i]) - float(r_hat[j]))
    else:
        s = float(u[i]) + noise
        innov = y - float(r_hat[i])
    gain, scale = innov / s, 1.0 / math.sqrt(s)
    r_hat[:nn] += u * gain
    pending[kp, :nn] = u * scale
    kp += 1
    f.sc[_KP] = kp
    if kp >= min(MAX_PENDING, max(8, int(math.sqrt(6.0 * nn)))):
        kf_flush(f)


def kf_step(f: FilterArrays, state: int, g: float) -> float:
    """Feed one global reward ``g`` observed in ``state``; the filtered r̂(state), or NaN (and
    nothing changed) when a new state needs room the caller must first make."""
    sc = f.sc
    k = int(f.node_of[state])
    nn = int(sc[_NN])
    if k < 0:
        if nn >= f.sigma.shape[0]:
            return math.nan
        k = nn
        f.node_of[state] = k
        f.sigma[k, :nn] = 0.0
        f.sigma[:nn, k] = 0.0
        f.sigma[k, k] = 1.0
        f.pending[:, k] = 0.0
        f.r_hat[k] = 0.0
        nn += 1
        sc[_NN] = nn
    t = int(sc[_KT])
    mu, var = noise_parameters(f.history, t, float(sc[_KMU0]), float(sc[_KVAR0]), float(sc[_KMINVAR]), f.history[:0])
    sc[_KMU], sc[_KVAR] = mu, var
    if t == 0:
        _kf_measure(f, nn, k, -1, g - mu, 1.0 + var)
    else:
        prev = int(sc[_PREVN])
        if prev != k:
            _kf_measure(f, nn, k, prev, g - float(sc[_KPREVG]) - mu, var)
    f.history[t % int(sc[_WIN])] = g - float(f.r_hat[k])
    sc[_KT] = t + 1
    sc[_KPREVG] = g
    sc[_PREVN] = k
    return float(f.r_hat[k])


def kf_run(f: FilterArrays, states: np.ndarray, rewards: np.ndarray, start: int, out: np.ndarray) -> int:
    """Filter a recorded stream from index ``start``; where it stopped (len = done, less = the
    filter needs room first)."""
    for t in range(start, states.shape[0]):
        r = kf_step(f, int(states[t]), float(rewards[t]))
        if math.isnan(r):
            return t
        out[t] = r
    return states.shape[0]
