"""The optimal-planner bound (issue #10 item 3): A* over box poses with the world's own
step (eq 3.12–3.14) and every joint push, the yardstick of the "steps ÷ optimal" column."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from world.config import WorldConfig
from world.dynamics import net_push
from world.kinematic import World
from learning.training.optimal import joint_moves, layout_bounds, optimal_steps


def _world(box, goal, obstacles=()) -> World:
    w = World(WorldConfig(), seed=0)
    w.reset()
    w.set_layout(box, goal, obstacles)
    return w


def test_a_straight_push_needs_the_distance_over_the_longest_step():
    """Box facing the goal 400 away, tolerance 20: three pushes of F = 10 from the rear face
    (a1, Fig 3.16) move it c_f·30 = 6 per step with no torque, so ⌈380 / 6⌉ = 64 steps."""
    w = _world((200.0, 350.0, 0.0), (600.0, 350.0))
    assert optimal_steps(w) == math.ceil((400 - 20) / (0.2 * 30))


def test_an_obstacle_in_the_way_costs_steps_and_the_start_pose_is_kept():
    """The box (eq 3.12-3.14) must swing round an obstacle that grazes its straight path; the
    search works on a copy of the world."""
    free = optimal_steps(_world((300.0, 350.0, 0.0), (500.0, 350.0)))
    blocked = _world((300.0, 350.0, 0.0), (500.0, 350.0), [(400.0, 400.0, 25.0)])
    before = blocked.pose.copy()
    assert optimal_steps(blocked) > free
    np.testing.assert_array_equal(blocked.pose, before)


def test_no_policy_beats_the_bound_on_its_layout():
    """Seeded random joint pushes on a fixed layout never reach the goal in fewer steps."""
    cfg = WorldConfig(max_steps=3000)
    w = World(cfg, seed=0)
    w.reset()
    w.set_layout((300.0, 300.0, 0.3), (420.0, 380.0), [(360.0, 420.0, 25.0)])
    bound = optimal_steps(w)
    assert bound is not None and bound > 0
    rng = np.random.default_rng(5)
    for _ in range(20):
        w.reset()
        w.set_layout((300.0, 300.0, 0.3), (420.0, 380.0), [(360.0, 420.0, 25.0)])
        while True:
            result = w.step([int(a) for a in rng.integers(0, 6, 3)])
            if result.done:
                break
        if result.reached:
            assert w.steps >= bound


def test_joint_moves_keep_one_push_per_distinct_effect_and_lose_none():
    w = World(WorldConfig(), seed=0)
    moves = joint_moves(w.forces, w.contacts, w.directions)
    effects = {tuple(np.round(net_push(m, w.forces, w.contacts, w.directions), 9)) for m in moves}
    assert len(effects) == len(moves) < 6 ** 3
    for joint in np.ndindex(6, 6, 6):
        assert tuple(np.round(net_push(np.array(joint), w.forces, w.contacts, w.directions), 9)) in effects


def test_bounds_of_the_evaluation_layouts_are_cached(tmp_path):
    cfg = WorldConfig(n_obstacles=3)
    cache = tmp_path / "optimal.json"
    first = layout_bounds(cfg, 7, 3, cache=cache)
    assert cache.exists() and len(first) == 3 and all(b is None or b > 0 for b in first)
    assert layout_bounds(cfg, 7, 3, cache=cache) == first
    store = json.loads(cache.read_text())
    [entry] = store.values()
    entry["0"] = 12345  # a value no search gives: seen again only if read from the cache
    cache.write_text(json.dumps(store))
    assert layout_bounds(cfg, 7, 3, cache=cache)[0] == 12345


def test_a_search_stopped_mid_way_keeps_the_bounds_it_found_and_goes_on_from_them(tmp_path):
    """Nothing is lost on a crash: a bound search (eq 3.12-3.14's box moves) stopped after its
    fourth layout has the four bounds in its cache, and the search run again gives the bounds an
    uninterrupted one gives."""
    cfg = WorldConfig(n_obstacles=3)
    cache = tmp_path / "optimal.json"
    done = 0

    def stop_after_four(n: int) -> None:
        nonlocal done
        done += n
        if done == 4:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        layout_bounds(cfg, 7, 6, cache=cache, progress=stop_after_four)
    [kept] = json.loads(cache.read_text()).values()
    assert sorted(kept, key=int) == ["0", "1", "2", "3"]
    assert layout_bounds(cfg, 7, 6, cache=cache) == layout_bounds(cfg, 7, 6)


def test_experiment_compare_writes_the_table_with_steps_over_optimal(tmp_path):
    """`sqkf experiment compare`: the learners on the same layouts, each row with its steps ÷ optimal."""
    from sqkf.cli import main

    assert main(["experiment", "compare", "--learners", "hysteretic,independent", "--untrained", "2", "--train", "2",
                 "--trained", "2", "--max-steps", "300", "--out", str(tmp_path), "--quiet", "--no-figures"]) == 0
    table = (tmp_path / "compare" / "comparison.md").read_text()
    rows = {line.split("|")[1].strip(): line.split("|") for line in table.splitlines()[2:] if line.startswith("| ")}
    assert set(rows) == {"hysteretic", "independent"}
    assert all(float(r[6]) >= 1.0 for r in rows.values())  # no learner beats the bound
    assert (tmp_path / "compare" / "optimal.json").exists()
