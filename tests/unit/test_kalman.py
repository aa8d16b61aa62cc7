"""The Kalman reward filter (thesis §4.2.2, eq 4.3-4.6, §4.2.2.3) against a dense
textbook filter built with filterpy, including the online re-estimation of μ and σ²."""

from __future__ import annotations

import numpy as np
import pytest

from dense_filter import dense_filter, observe, predict
from learning.learners.kalman import RewardFilter


def dense_reference(states, rewards, n_states, window=201, var0=0.1, mu0=0.0, min_var=1e-9):
    """§4.2.2.2 as written, indexed by world state; after `window` steps μ and σ² come from
    the last `window` b̂ values."""
    kf = dense_filter(n_states)
    b_hist, filtered = [], []
    for s, g in zip(states, rewards):
        predict(kf, b_hist, window, mu0, var0, min_var)
        observe(kf, s, g)
        b_hist.append(kf.x[-1, 0])
        filtered.append(kf.x[s, 0])
    return np.array(filtered), kf.x[:-1, 0].copy(), np.array(b_hist)


def stream(rng, n_states, steps, stay=0.4, drift=0.05, noise=0.3):
    """States that often repeat (as in box pushing) and a global reward r(s) + random-walk b."""
    true_r = rng.normal(0.0, 1.0, n_states)
    states = [int(rng.integers(n_states))]
    for _ in range(steps - 1):
        states.append(states[-1] if rng.random() < stay else int(rng.integers(n_states)))
    b = np.cumsum(rng.normal(drift, noise, steps))
    return states, true_r[states] + b


@pytest.mark.parametrize("n_states, steps, window", [(8, 2000, 201), (16, 3000, 201), (64, 3000, 201), (32, 2500, 50)])
def test_matches_dense_textbook_filter_including_reestimation(rng, n_states, steps, window):
    """§4.2.2.2-4.2.2.3: same filtered reward every step and same final r̂ as filterpy, to 1e-8."""
    states, rewards = stream(rng, n_states, steps)
    ref_filtered, ref_r, ref_b = dense_reference(states, rewards, n_states, window=window)
    f = RewardFilter(n_states, window=window, capacity=2)
    fast = np.array([f.update(s, g) for s, g in zip(states, rewards)])
    np.testing.assert_allclose(fast, ref_filtered, rtol=0, atol=1e-8)
    np.testing.assert_allclose(f.estimates(), ref_r, rtol=0, atol=1e-8)
    assert f.bias == pytest.approx(ref_b[-1], abs=1e-8)


def test_reestimated_noise_parameters_follow_the_b_increments(rng):
    """§4.2.2.3: μ_t is the mean and σ²_t the variance of the last n−1 b̂ increments."""
    states, rewards = stream(rng, 8, 600)
    f = RewardFilter(8, window=201)
    bs = []
    for s, g in zip(states, rewards):
        f.update(s, g)
        bs.append(f.bias)
    f.update(states[-1], rewards[-1])  # the next step uses the window ending at the last b̂
    inc = np.diff(np.array(bs[-201:]))
    assert f.mu == pytest.approx(inc.mean(), abs=1e-12)
    assert f.variance == pytest.approx(((inc - inc.mean()) ** 2).mean(), abs=1e-12)


def test_repeated_state_changes_no_reward_estimate(rng):
    """With the state unchanged the exact observation only re-pins b: every r̂ stays put."""
    f = RewardFilter(16)
    for s, g in [(3, 1.0), (5, 0.2), (9, -0.4)]:
        f.update(s, g)
    before = f.estimates()
    for g in rng.normal(size=20):
        f.update(9, float(g))
    np.testing.assert_array_equal(f.estimates(), before)


def test_unvisited_states_keep_their_prior_mean():
    """x0 = 0: a state never observed is never corrected."""
    f = RewardFilter(8192)
    for s, g in [(10, 1.0), (11, 2.0), (10, 1.5)]:
        f.update(s, g)
    est = f.estimates()
    assert np.count_nonzero(est) == 2 and est[10] != 0 and est[11] != 0


def test_memory_grows_with_visited_states_not_with_the_state_space():
    """|S| = 8192 would need an 8193² covariance; the filter keeps one over visited states only."""
    f = RewardFilter(8192, capacity=16)
    for t in range(200):
        f.update(t % 40, float(t % 7))
    assert f.n_visited == 40
    assert f.f.sigma.shape[0] < 128


def test_capacity_growth_keeps_the_estimates(rng):
    states, rewards = stream(rng, 64, 800)
    small, big = RewardFilter(64, capacity=2), RewardFilter(64, capacity=64)
    for s, g in zip(states, rewards):
        assert small.update(s, g) == big.update(s, g)


@pytest.mark.parametrize("kwargs, field", [({"window": 1}, "window"), ({"var0": 0.0}, "var0")])
def test_bad_parameters_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        RewardFilter(8, **kwargs)


def test_state_outside_the_space_is_refused_and_nothing_changes():
    f = RewardFilter(8)
    f.update(1, 0.5)
    with pytest.raises(ValueError, match="state"):
        f.update(8, 0.5)
    assert f.steps == 1
