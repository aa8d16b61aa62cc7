"""The dense textbook Kalman filter of thesis eq 4.5-4.6 (filterpy), which the reward filters
are tested against: x = (r, b), A = I, B u = (0…0, μ), Σ1 = diag(0…0, σ²), Σ2 = 0, x0 = 0,
P0 = I, with μ and σ² re-estimated as §4.2.2.3 prints it; and the entry-indexed model on it,
with a stream of pushes to feed it."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from filterpy.kalman import KalmanFilter


def dense_filter(n_rewards: int) -> KalmanFilter:
    """A filter over ``n_rewards`` rewards plus b (the last component); filterpy is imported here,
    not with the module, since it brings scipy.stats (a second of CPU for every worker that collects)."""
    from filterpy.kalman import KalmanFilter

    n = n_rewards + 1
    kf = KalmanFilter(dim_x=n, dim_z=1, dim_u=n)
    kf.x = np.zeros((n, 1))
    kf.P = np.eye(n)
    kf.F = np.eye(n)
    kf.R = np.zeros((1, 1))
    kf.B = np.zeros((n, n))
    kf.B[-1, -1] = 1.0
    return kf


def predict(kf: KalmanFilter, b_hist: list[float], window: int, mu0: float, var0: float, min_var: float,
            counted: list[bool] | None = None) -> None:
    """The prediction of step len(b_hist): the initial μ, σ² for the first ``window`` steps, then
    the mean and variance of the increments of the last ``window`` values of b̂ (only those
    ``counted`` marks, if given: counted[u] for the increment into b̂ of step u)."""
    inc = np.diff(np.array(b_hist[-window:]))
    if counted is not None and len(b_hist) >= window:
        inc = inc[np.array(counted[-window + 1:], dtype=bool)]
    if len(b_hist) < window or len(inc) < 2:
        mu, var = mu0, var0
    else:
        mu = inc.sum() / len(inc)
        var = ((inc - mu) ** 2).sum() / len(inc)
    n = kf.x.shape[0]
    kf.Q = np.zeros((n, n))
    kf.Q[-1, -1] = max(var, min_var)
    u = np.zeros((n, 1))
    u[-1, 0] = mu
    kf.predict(u=u)


def observe(kf: KalmanFilter, index: int, g: float) -> None:
    """g = r(index) + b, exactly (Σ2 = 0)."""
    H = np.zeros((1, kf.x.shape[0]))
    H[0, index] = H[0, -1] = 1.0
    kf.update(np.array([[g]]), H=H)


def dense_entry_reference(steps, n_states, width, window=201, var0=0.1, mu0=0.0, min_var=1e-9, change_var=0.0,
                          cut=False):
    """x = (r(e) for all |S|·width entries, b); when the world state changes, P[b, r] ← 0 and
    P[b, b] += change_var after the prediction. ``cut`` is the limit P[b, b] → ∞: the
    observation leaves r as it is, b = g − r(e) exactly, and b's jump there is left out of
    the μ, σ² estimate."""
    kf = dense_filter(n_states * width)
    b_hist, filtered, prev_s, counted = [], [], None, []
    for s, code, g in steps:
        predict(kf, b_hist, window, mu0, var0, min_var, counted if cut else None)
        counted.append(not (cut and prev_s is not None and s != prev_s))
        e = s * width + code
        if prev_s is not None and s != prev_s and cut:
            kf.x[-1, 0] = g - kf.x[e, 0]
            kf.P[-1, :] = -kf.P[e, :]
            kf.P[:, -1] = -kf.P[:, e]
            kf.P[-1, -1] = kf.P[e, e]
        elif prev_s is not None and s != prev_s:
            kf.P[-1, :-1] = 0.0
            kf.P[:-1, -1] = 0.0
            kf.P[-1, -1] += change_var
            observe(kf, e, g)
        else:
            observe(kf, e, g)
        b_hist.append(kf.x[-1, 0])
        filtered.append(kf.x[s * width + code, 0])
        prev_s = s
    return np.array(filtered), kf.x[:-1, 0].reshape(n_states, width).copy(), kf.P, np.array(b_hist)


def entry_stream(rng, n_states, width, steps, stay=0.7, drift=0.05, noise=0.3):
    """World states that persist for a while (79 % of box-pushing steps keep the state), an
    entry drawn afresh each step, and a global reward r(s, a) + random-walk b."""
    true_r = rng.normal(0.0, 1.0, (n_states, width))
    s = int(rng.integers(n_states))
    b = np.cumsum(rng.normal(drift, noise, steps))
    out = []
    for t in range(steps):
        if t and rng.random() > stay:
            s = int(rng.integers(n_states))
        code = int(rng.integers(width))
        out.append((s, code, float(true_r[s, code] + b[t])))
    return out
