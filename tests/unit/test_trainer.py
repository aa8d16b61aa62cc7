"""The fast trainer runs the same functions as the step-by-step agent path, and the
thesis protocol (§4.3) resets, reloads and resumes as specified."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from world.config import WorldConfig
from world.kinematic import World
from learning.learners import LearnerConfig, make_team
from learning.training.experiment import Protocol, run_protocol, run_trained, run_untrained
from learning.training.stepwise import run_round_stepwise
from learning.training.trainer import Trainer

SMALL = WorldConfig(max_steps=600, dynamic_rate=0.01)


@pytest.mark.parametrize("kind, kalman, world_cfg, storage",
                         [("independent", True, SMALL, "auto"), ("team", True, SMALL, "auto"),
                          ("sqkf", True, SMALL, "auto"), ("sqkf", False, SMALL, "auto"),
                          ("sqkf", True, SMALL.model_copy(update={"reward_bias": 0.2}), "auto"),
                          ("sqkf", True, SMALL, "information")])
def test_compiled_rounds_equal_step_by_step_rounds(kind, kalman, world_cfg, storage):
    """Same seed → same actions, box trajectory and rewards, whether the round runs in the
    compiled loop or robot by robot through `Learner.select/learn` and `World.step` (also
    with eq 4.4's drifting offset on the reward, and with every entry filter in information form)."""
    cfg = LearnerConfig(kind=kind, kalman=kalman, kalman_storage=storage)
    trainer = Trainer(world_cfg, cfg, seed=21)
    world = World(world_cfg, seed=21)
    learners = make_team(cfg, seed=21)
    for _ in range(3):
        fast = trainer.run_round(record=True)
        actions, rewards, poses = run_round_stepwise(world, learners)
        np.testing.assert_array_equal(fast.trace.actions, actions)
        np.testing.assert_array_equal(fast.trace.rewards, rewards)
        np.testing.assert_array_equal(fast.trace.poses, poses)
    exported = trainer.team.learners()
    for mine, theirs in zip(exported, learners):
        np.testing.assert_array_equal(mine.table, theirs.table)


@pytest.mark.parametrize("release, margin, radius, clearance, target, obstacles, eps, window",
                         [("nearer", 20.0, 260.0, 15.0, "straight", "sensed", 2.0, 3),
                          ("away", 60.0, 400.0, 5.0, "path", "remembered", 5.0, 4)])
def test_arbitrated_compiled_rounds_equal_step_by_step_rounds(release, margin, radius, clearance, target, obstacles,
                                                              eps, window):
    """§2.5 in the trainer: the compiled loop asks for the leader's plan whenever the switch
    hands it the rights, and gives exactly the rounds of the step-by-step path with an
    `PlanArbitrator` and `BoxPlanner` (planned steps included, the robots learning from them),
    for either reading of when the robots are away from the local minimum, of what the planner
    aims for and plans around, and any local environment and detector (ε_m, n)."""
    from learning.planning.arbitrator import arbitrator_for
    from learning.planning.box_planner import planner_for

    world_cfg = WorldConfig(max_steps=400)
    cfg = LearnerConfig(kind="sqkf", arbitrate=True, plan_release=release, plan_margin=margin, plan_radius=radius,
                        plan_clearance=clearance, plan_target=target, plan_obstacles=obstacles,
                        plan_eps=eps, plan_window=window)
    trainer = Trainer(world_cfg, cfg, seed=4)
    world = World(world_cfg, seed=4)
    arbitrator, planner, learners = arbitrator_for(cfg), planner_for(world_cfg, cfg), make_team(cfg, seed=4)
    planned = 0
    for _ in range(3):
        fast = trainer.run_round(record=True)
        actions, rewards, poses = run_round_stepwise(world, learners, arbitrator=arbitrator, planner=planner)
        np.testing.assert_array_equal(fast.trace.actions, actions)
        np.testing.assert_array_equal(fast.trace.rewards, rewards)
        planned += fast.planned
    assert planned > 0 and any(m == "planning" for _, m in arbitrator.switches)
    for mine, theirs in zip(trainer.team.learners(), learners):
        np.testing.assert_array_equal(mine.table, theirs.table)


def _one_round(trainer: Trainer, seed: int, k: int) -> tuple[int, float]:
    trainer.reseed_world(seed, first_round=k)
    r = trainer.run_round()
    return r.steps, r.reward_sum


def test_goal_moved_mid_round_is_the_same_in_both_paths():
    """Fig 3.11: a goal moved at step 40 redirects the round identically in the compiled loop
    and in the step-by-step path (`World.move_goal`)."""
    cfg = LearnerConfig(kind="independent")
    moves = np.array([[40.0, 120.0, 600.0]])
    trainer = Trainer(SMALL, cfg, seed=5)
    fast = trainer.run_round(record=True, goal_moves=moves)
    world = World(SMALL, seed=5)
    actions, rewards, poses = run_round_stepwise(world, make_team(cfg, seed=5), goal_moves=moves)
    np.testing.assert_array_equal(fast.trace.rewards, rewards)
    np.testing.assert_array_equal(fast.trace.poses, poses)
    np.testing.assert_array_equal(trainer.world.goal, [120.0, 600.0])


def test_five_robots_train_the_same_rounds_with_the_last_two_filters_in_information_form():
    """§4.2.2's filter held two ways: with five robots the fourth and fifth (360 and 720 entries
    per state) take the information form by default, and the team plays the rounds the
    covariance form gives, its tables to 1e-6."""
    world = SMALL.model_copy(update={"n_robots": 5})
    teams = {}
    for storage in ("auto", "covariance"):
        trainer = Trainer(world, LearnerConfig(n_robots=5, kalman_storage=storage), seed=3)
        teams[storage] = trainer, [trainer.run_round(record=True).trace.actions for _ in range(3)]
    assert list(teams["auto"][0].team.forms) == [0, 0, 0, 1, 1]
    for a, b in zip(teams["auto"][1], teams["covariance"][1]):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_allclose(teams["auto"][0].team.tables, teams["covariance"][0].team.tables, rtol=0, atol=1e-6)


def test_a_checkpoint_resumes_only_with_the_forms_its_filters_were_held_in():
    world = SMALL.model_copy(update={"n_robots": 5})
    trainer = Trainer(world, LearnerConfig(n_robots=5), seed=3)
    trainer.run_round()
    data = trainer.team.checkpoint_arrays()
    Trainer(world, LearnerConfig(n_robots=5), seed=3).team.restore_checkpoint(data)  # the same forms resume
    with pytest.raises(ValueError, match="filter_forms.*covariance, covariance, covariance, information, information"):
        Trainer(world, LearnerConfig(n_robots=5, kalman_storage="covariance"), seed=3).team.restore_checkpoint(data)


def test_untrained_rounds_each_start_from_zero_tables():
    """§4.3: 'the Q-table entries of each robot is filled with zeros' at every untrained
    round, so round k gives what novice robots give on that layout alone."""
    trainer = Trainer(SMALL, LearnerConfig(kind="independent"), seed=2)
    results = run_untrained(trainer, 3, seed=5)
    for k, r in enumerate(results):
        novice = Trainer(SMALL, LearnerConfig(kind="independent"), seed=2)
        assert (r.steps, r.reward_sum) == _one_round(novice, 5, k)


def test_trained_rounds_each_reload_the_trained_tables():
    """§4.3: after training, every round starts from the reloaded trained tables: round k
    gives what the trained robots give on that layout alone, and the tables are unchanged."""
    def trained() -> Trainer:
        t = Trainer(SMALL, LearnerConfig(kind="independent"), seed=3)
        for _ in range(5):
            t.run_round()
        return t

    trainer = trained()
    snap = trainer.team.snapshot()["tables"]
    results = run_trained(trainer, 3, seed=77)
    np.testing.assert_array_equal(trainer.team.tables, snap)
    for k, r in enumerate(results):
        assert (r.steps, r.reward_sum) == _one_round(trained(), 77, k)


def test_interrupted_protocol_resumes_to_the_same_results(tmp_path: Path):
    """Resumable training: a run cut after a checkpoint finishes exactly like an uncut one."""
    world = WorldConfig(max_steps=400)
    cfg = LearnerConfig(kind="sqkf")
    full = run_protocol(world, cfg, Protocol(untrained=2, train=6, trained=2, seed=4, checkpoint_every=3))
    out = tmp_path / "run"
    protocol = Protocol(untrained=2, train=6, trained=2, seed=4, checkpoint_every=3)

    calls = {"n": 0}

    def stop_after_checkpoint(phase: str, n: int) -> None:
        if phase == "train":
            calls["n"] += n
            if calls["n"] == 4:  # the checkpoint at 3 rounds is on disk
                raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_protocol(world, cfg, protocol, out, stop_after_checkpoint)
    assert (out / "checkpoint.ckpt").exists()
    resumed = run_protocol(world, cfg, protocol, out)
    for phase in ("untrained", "train", "trained"):
        assert [r.steps for r in resumed["_results"][phase]] == [r.steps for r in full["_results"][phase]]
    assert not (out / "checkpoint.ckpt").exists()
    assert (out / "rounds.csv").read_text().count("\n") == 1 + 2 + 6 + 2


def test_the_annealed_reading_carries_tau_across_rounds_down_to_its_floor():
    """§4.2.1: τ starts at 0.99 and is multiplied by 0.999 at every step; `sqkf-annealed` never
    restarts it, so after rounds of n1 and n2 steps each robot's τ is 0.99·0.999^(n1+n2), and
    it stops at the 0.1 floor."""
    from learning.training.variants import learner_config

    trainer = Trainer(WorldConfig(max_steps=300), learner_config("sqkf-annealed", 3), seed=4)
    n1 = trainer.run_round().steps
    n2 = trainer.run_round().steps
    np.testing.assert_allclose(trainer.team.taus, 0.99 * 0.999 ** (n1 + n2), rtol=1e-9)
    for _ in range(12):
        trainer.run_round()
    np.testing.assert_array_equal(trainer.team.taus, 0.1)


def test_world_and_learner_robot_counts_must_agree():
    with pytest.raises(ValueError, match="n_robots"):
        Trainer(WorldConfig(n_robots=3), LearnerConfig(kind="team", n_robots=2), seed=0)


@pytest.mark.parametrize("kind", ["independent", "team"])
def test_training_shortens_the_rounds(kind):
    """Fig 3.32 / 3.26: after training the robots need fewer steps per round than novices
    on the same evaluation layouts (seeded, 150 / 2,000 / 150 rounds)."""
    summary = run_protocol(WorldConfig(), LearnerConfig(kind=kind), Protocol(untrained=150, train=2000, trained=150,
                                                                             seed=3))
    assert summary["trained"]["steps_median"] < summary["untrained"]["steps_median"]
    assert summary["trained"]["avg_reward_mean"] > summary["untrained"]["avg_reward_mean"]


@pytest.mark.slow
def test_thesis_protocol_full_size_sqkf_runs_to_completion(tmp_path: Path):
    """§4.3 at full size for SQKF (500 / 10,000 / 500 rounds): experiment-scale, run with -m slow."""
    summary = run_protocol(WorldConfig(), LearnerConfig(kind="sqkf"), Protocol(seed=0), tmp_path)
    assert summary["untrained"]["rounds"] == 500 and summary["trained"]["rounds"] == 500
    assert (tmp_path / "tables.npz").exists()


@pytest.mark.parametrize("damage", ["truncate", "flip", "foreign"])
def test_a_damaged_checkpoint_is_reported_and_never_loaded(tmp_path: Path, damage: str):
    """A truncated file, one flipped byte, or a file that is not a checkpoint: the run stops
    with a message naming the file and the damage, and the file is left as it was."""
    from learning.training.checkpoint import CheckpointError, read_checkpoint, write_checkpoint

    world = WorldConfig(max_steps=100)
    cfg = LearnerConfig(kind="sqkf")
    out = tmp_path / "run"
    protocol = Protocol(untrained=1, train=4, trained=1, seed=2, checkpoint_every=2)

    def stop(phase: str, n: int, seen={"n": 0}) -> None:
        seen["n"] += n if phase == "train" else 0
        if seen["n"] == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_protocol(world, cfg, protocol, out, stop)
    ckpt = out / "checkpoint.ckpt"
    read_checkpoint(ckpt)  # whole
    raw = ckpt.read_bytes()
    damaged = {"truncate": raw[: len(raw) // 2], "flip": raw[:-100] + bytes([raw[-100] ^ 0x40]) + raw[-99:],
               "foreign": b"PK\x03\x04" + raw[4:]}[damage]
    ckpt.write_bytes(damaged)
    match = {"truncate": "truncated", "flip": "corrupt", "foreign": "not an sqkf checkpoint"}[damage]
    with pytest.raises(CheckpointError, match=match):
        run_protocol(world, cfg, protocol, out)
    assert ckpt.read_bytes() == damaged
    assert not (out / "tables.npz").exists()
    write_checkpoint(tmp_path / "ok.ckpt", {"a": np.arange(3)})
    np.testing.assert_array_equal(read_checkpoint(tmp_path / "ok.ckpt")["a"], np.arange(3))
