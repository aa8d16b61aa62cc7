"""World lifecycle (docs/architecture.md §3): seeded layouts, round ends, dynamic obstacles (§4.3),
the goal moved mid-round (Fig 3.11), and bad input that changes nothing."""

from __future__ import annotations

import random

import numpy as np
import pydantic
import pytest

from world.config import WorldConfig
from world.dynamics import box_overlaps_circle
from world.kinematic import World


def layout(seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    w = World(seed=seed)
    obs = w.reset()
    return obs.box, obs.goal, obs.obstacles


def test_same_seed_gives_the_same_layout():
    """docs/architecture.md §3: all randomness comes from the seed."""
    a, b = layout(7), layout(7)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)


def test_layout_ignores_the_global_random_generators():
    """No global RNG anywhere: reseeding numpy's and Python's globals changes nothing."""
    np.random.seed(1)
    random.seed(1)
    a = layout(3)
    np.random.seed(99)
    random.seed(99)
    b = layout(3)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)


def test_each_round_draws_a_new_layout():
    """§3.4.4: every new round selects the box, obstacles and goal at random."""
    w = World(seed=5)
    first = w.reset().goal
    second = w.reset().goal
    assert not np.array_equal(first, second)


def test_layouts_keep_obstacles_off_the_box_and_the_goal():
    """docs/architecture.md §3: obstacles never overlap the start box or the goal."""
    cfg = WorldConfig()
    for seed in range(100):
        box, goal, obstacles = layout(seed)
        assert len(obstacles) == cfg.n_obstacles
        for ox, oy, r in obstacles:
            assert not box_overlaps_circle(box[0], box[1], box[2], 60.0, 40.0, ox, oy, r)
            assert np.hypot(ox - goal[0], oy - goal[1]) >= r + np.hypot(60, 40) - 1e-9


def test_round_ends_when_the_box_is_within_the_goal_tolerance():
    """docs/architecture.md §3: the round ends at the goal (box centre within the tolerance)."""
    w = World(WorldConfig(n_obstacles=0, goal_tolerance=20.0), seed=1)
    w.reset()
    w.pose[:] = (400.0, 300.0, 0.0)
    w.goal[:] = (430.0, 300.0)
    assert not w.step([0, 0, 0]).done        # 6 units pushed, 24 left
    res = w.step([0, 0, 0])                  # 18 left, within 20
    assert res.reached and res.done and not res.truncated


def test_round_is_truncated_at_max_steps():
    """§3.5.4: a round ends at the step cap even if the goal was not reached."""
    w = World(WorldConfig(max_steps=3), seed=2)
    w.reset()
    results = [w.step([0, 1, 2]) for _ in range(3)]
    assert [r.truncated for r in results] == [False, False, True]


def test_dynamic_obstacles_appear_and_disappear_but_never_on_the_box():
    """§4.3: obstacles may occur and disappear randomly; an appearing one never overlaps the box."""
    w = World(WorldConfig(dynamic_rate=0.5, removable_fraction=1.0), seed=11)
    w.reset()
    counts, changed = [], 0
    for _ in range(300):
        res = w.step([0, 2, 3])
        changed += res.obstacles_changed
        counts.append(int(w.active.sum()))
        for (ox, oy, r), on in zip(w.obstacles, w.active):
            if on:
                assert not box_overlaps_circle(*w.pose, 60.0, 40.0, ox, oy, r)
        if res.done:
            w.reset()
    assert changed > 0 and len(set(counts)) > 1


def test_the_shipped_section_4_3_world_lets_every_obstacle_come_and_go():
    """§4.3: "the obstacles may occur and disappear randomly in the path". The world file the
    experiment runs it with (`deploy/worlds/dynamic.json`) flags every obstacle removable, and
    within one round of 1,000 steps each of them is seen both present and absent."""
    from protocol.config_files import model_from_file
    from repo_paths import DEPLOY

    cfg = model_from_file(DEPLOY / "worlds" / "dynamic.json", WorldConfig, "--world-config")
    assert cfg.removable_fraction == 1.0 and cfg.dynamic_rate > 0
    w = World(cfg, seed=3)
    w.reset()
    seen_on, seen_off = np.zeros(cfg.n_obstacles, bool), np.zeros(cfg.n_obstacles, bool)
    for _ in range(1000):
        assert not w.step([0, 1, 0]).done  # a1 + a2 cancel: the box creeps along +x
        seen_on |= w.active
        seen_off |= ~w.active
    assert seen_on.all() and seen_off.all()


def test_static_world_keeps_every_obstacle():
    """dynamic_rate = 0 (the default) leaves the obstacle set alone."""
    w = World(seed=11)
    w.reset()
    assert sum(w.step([0, 2, 3]).obstacles_changed for _ in range(50)) == 0


def test_goal_moved_mid_round_redirects_the_distance_reward():
    """Fig 3.11: after the goal moves behind the box, pushing forward is punished by eq 3.15."""
    w = World(WorldConfig(n_obstacles=0), seed=3)
    w.reset()
    w.pose[:] = (400.0, 300.0, 0.0)
    w.goal[:] = (800.0, 300.0)
    assert w.step([0, 0, 0]).r_distance > 0
    w.move_goal(100.0, 300.0)
    assert w.step([0, 0, 0]).r_distance < 0


def test_goal_outside_the_world_is_refused_and_nothing_changes():
    w = World(seed=3)
    w.reset()
    before = w.goal.copy()
    with pytest.raises(ValueError, match="goal"):
        w.move_goal(2000.0, 10.0)
    np.testing.assert_array_equal(w.goal, before)


@pytest.mark.parametrize("actions, match", [([0, 1], "expected 3"), ([0, 1, 6], r"actions\[2\]"),
                                             ([0, -2, 2], r"actions\[1\]"), ([0, 1.5, 2], r"actions\[1\]")])
def test_bad_actions_are_refused_and_nothing_changes(actions, match):
    """Bad input: the message names the robot's slot, and the box does not move."""
    w = World(seed=4)
    w.reset()
    pose = w.pose.copy()
    with pytest.raises(ValueError, match=match):
        w.step(actions)
    np.testing.assert_array_equal(w.pose, pose)
    assert w.steps == 0


def test_an_absent_robot_pushes_with_no_force():
    """Eq 3.12-3.14 with a member gone (§2.8): slot −1 moves the box as a robot of force 0 would."""
    from world.dynamics import net_push

    w = World(seed=4)
    w.reset()
    before = w.pose.copy()
    w.step([0, -1, 3])
    fx, fy, torque = net_push(np.array([0, 0, 3]), np.array([10.0, 0.0, 10.0]), w.contacts, w.directions)
    # eq 3.12-3.14: translation c_f·|ΣF| along ΣF (box frame), rotation c_t·Γ degrees
    c, s = np.cos(before[2]), np.sin(before[2])
    step = w.config.c_f * np.array([c * fx - s * fy, s * fx + c * fy])
    np.testing.assert_allclose(w.pose[:2] - before[:2], step, atol=1e-9)
    np.testing.assert_allclose(w.pose[2] - before[2], np.radians(w.config.c_t * torque), atol=1e-9)
    assert w.steps == 1


@pytest.mark.parametrize("kwargs, field", [({"width": -5}, "width"), ({"n_robots": 3, "forces": (10.0, 10.0)}, "forces"),
                                           ({"obstacle_radius_min": 50, "obstacle_radius_max": 10}, "obstacle_radius_max"),
                                           ({"bogus": 1}, "bogus")])
def test_invalid_config_names_the_field(kwargs, field):
    with pytest.raises(pydantic.ValidationError, match=field):
        WorldConfig(**kwargs)


def test_reward_bias_adds_a_random_walk_restarted_each_round():
    """eq 4.3-4.4: with ``reward_bias`` σ the reward the robots receive is the eq 3.18 reward
    plus b_t, b_{t+1} = b_t + z_t, z_t ~ N(0, σ²), and b starts at 0 with every round."""
    sigma = 0.3
    world = World(WorldConfig(reward_bias=sigma, n_obstacles=0, max_steps=4000), seed=2)
    w1, w2, w3 = world.config.weights
    incs, firsts = [], []
    for _ in range(2):
        world.reset()
        prev = 0.0
        for t in range(1500):
            r = world.step([0, 2, 4])
            b = r.reward - (w1 * r.r_distance + w2 * r.r_rotation + w3 * r.r_obstacle)
            (firsts if t == 0 else incs).append(b - prev)
            prev = b
            if r.done:
                break
    incs = np.array(incs)
    assert abs(incs.mean()) < 0.03 and abs(incs.std() - sigma) < 0.02
    assert all(abs(f) < 5 * sigma for f in firsts)  # one step of the walk from 0, not the last round's b


def test_reward_bias_is_for_the_kinematic_world():
    with pytest.raises(ValueError, match="reward_bias"):
        WorldConfig(reward_bias=0.1, backend="physics")
