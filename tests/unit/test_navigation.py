"""The local planner's navigation potential function (thesis eq 2.1–2.5, Alg 2.1, after
Rimon & Koditschek 1992) and the local-minimum detector of §2.5."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from learning.planning.navigation import LocalEnvironment, LocalMinimumDetector, descend, gradient, potential


def random_environment(rng: np.random.Generator, n_obstacles: int = 6, radius: float = 200.0) -> LocalEnvironment:
    """A bounded local environment (Fig 2.4) with disjoint disc obstacles and a free goal."""
    obstacles: list[tuple[float, float, float]] = []
    while len(obstacles) < n_obstacles:
        r = rng.uniform(10, 30)
        ang, d = rng.uniform(0, 2 * math.pi), rng.uniform(0, radius - r - 15)
        x, y = d * math.cos(ang), d * math.sin(ang)
        if all(math.hypot(x - ox, y - oy) > r + orr + 15 for ox, oy, orr in obstacles):
            obstacles.append((x, y, r))
    while True:
        g = rng.uniform(-0.8 * radius, 0.8 * radius, 2)
        if all(math.hypot(g[0] - ox, g[1] - oy) > orr + 5 for ox, oy, orr in obstacles):
            return LocalEnvironment((0.0, 0.0), radius, tuple(obstacles), (float(g[0]), float(g[1])))


def free_point(env: LocalEnvironment, rng: np.random.Generator, margin: float = 5.0) -> np.ndarray:
    while True:
        q = rng.uniform(-env.radius, env.radius, 2)
        if env.clearance(q) > margin:
            return q


def test_potential_is_zero_at_the_goal_and_one_on_every_boundary():
    """eq 2.5 with the product of the βᵢ: φ(goal) = 0, φ = 1 where any βᵢ = 0."""
    env = LocalEnvironment((0.0, 0.0), 100.0, ((30.0, 0.0, 10.0),), (-50.0, 10.0))
    assert potential(env, env.goal) == 0.0
    assert potential(env, (40.0, 0.0)) == pytest.approx(1.0)  # on the obstacle's edge
    assert potential(env, (0.0, 100.0)) == pytest.approx(1.0)  # on the outer circle
    assert 0.0 < potential(env, (0.0, -40.0)) < 1.0


def test_analytic_gradient_matches_finite_differences():
    rng = np.random.default_rng(5)
    env = random_environment(rng)
    for _ in range(20):
        q = free_point(env, rng, margin=10.0)
        h = 1e-4
        fd = [(potential(env, q + h * e) - potential(env, q - h * e)) / (2 * h) for e in np.eye(2)]
        np.testing.assert_allclose(gradient(env, q), fd, rtol=1e-4, atol=1e-10)


def test_gradient_descent_reaches_the_goal_without_touching_obstacles_in_random_environments():
    """Alg 2.1 on φ: a unique minimum at the goal (Rimon & Koditschek), so descent from
    random free starts ends at the goal, and the step rule keeps it off every obstacle."""
    rng = np.random.default_rng(2008)
    for _ in range(25):
        env = random_environment(rng)
        for _ in range(4):
            result = descend(env, free_point(env, rng))
            assert result.reached
            assert result.min_clearance > 0
            assert all(env.free(q) for q in result.path)


def test_the_only_grid_minimum_is_at_the_goal():
    """Sampled on a grid, no free point is lower than all its neighbours except next to the goal."""
    rng = np.random.default_rng(7)
    env = random_environment(rng, n_obstacles=5)
    step = 4.0
    xs = np.arange(-env.radius, env.radius + step, step)
    phi = np.full((len(xs), len(xs)), np.inf)
    for i, x in enumerate(xs):
        for j, y in enumerate(xs):
            if env.clearance((x, y)) > 2 * step:
                phi[i, j] = potential(env, (x, y))
    minima = []
    for i in range(1, len(xs) - 1):
        for j in range(1, len(xs) - 1):
            block = phi[i - 1:i + 2, j - 1:j + 2]
            if np.isfinite(block).all() and phi[i, j] == block.min():
                minima.append((xs[i], xs[j]))
    assert minima and all(math.dist(m, env.goal) <= 2 * step for m in minima)


def test_the_printed_sum_form_lets_paths_run_into_obstacles():
    """Why the product: with eq 2.3's sum, φ does not rise at an obstacle's edge, and
    descent from behind an obstacle presses against it instead of going round."""
    env = LocalEnvironment((0.0, 0.0), 200.0, ((0.0, 0.0, 40.0),), (150.0, 0.0), combine="sum")
    result = descend(env, (-150.0, 5.0))
    assert not result.reached and result.min_clearance < 1.0
    product = dataclasses.replace(env, combine="product")
    assert descend(product, (-150.0, 5.0)).reached


def test_environment_refuses_a_goal_inside_an_obstacle():
    with pytest.raises(ValueError, match="goal"):
        LocalEnvironment((0.0, 0.0), 100.0, ((0.0, 0.0, 20.0),), (5.0, 5.0))


def test_detector_reports_a_local_minimum_after_n_moves_within_eps():
    """§2.5: n ≥ 3 successive positions within ε_m of q_i ⇒ a local minimum."""
    det = LocalMinimumDetector(n=3, eps=5.0)
    assert not any(det.observe((10.0 * i, 0.0)) for i in range(5))  # moving: no
    assert [det.observe(p) for p in [(100.0, 0.0), (101.0, 1.0), (99.0, -2.0), (100.5, 0.5)]] == [
        False, False, False, True]


def test_detector_needs_at_least_three_positions():
    with pytest.raises(ValueError, match="n >= 3"):
        LocalMinimumDetector(n=2)
