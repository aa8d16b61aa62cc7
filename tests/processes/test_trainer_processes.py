"""A training run is a process that may be killed at any moment (issue #9 item 3): the same command
started again resumes from its last checkpoint to the tables an uninterrupted run writes."""

from __future__ import annotations

from pathlib import Path

import pytest

from learning.learners import LearnerConfig


def _experiment(out: Path, *extra: str) -> list[str]:
    import sys

    return [sys.executable, "-m", "sqkf", "experiment", "thesis", "--learners", "sqkf", "--untrained", "2",
            "--train", "200", "--trained", "2", "--checkpoint-every", "20", "--max-steps", "300", "--seed", "6",
            "--out", str(out), "--quiet", "--no-figures", *extra]


@pytest.mark.long
def test_a_trainer_killed_at_a_random_moment_resumes_to_the_same_tables(tmp_path: Path):
    """Persistence (issue #9 item 3): SIGKILL at a seeded random moment after the first
    checkpoint, then the same command again: the final Q-tables, visit counts and Kalman
    filter state equal an uninterrupted run's bit for bit."""
    import signal
    import subprocess

    import numpy as np

    from learning.learners.persistence import load_team_arrays, read_metadata
    from waiting import wait_until

    whole, cut = tmp_path / "whole", tmp_path / "cut"
    assert subprocess.run(_experiment(whole), capture_output=True).returncode == 0
    proc = subprocess.Popen(_experiment(cut), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        ckpt = cut / "thesis" / "sqkf" / "seed6" / "checkpoint.ckpt"
        assert wait_until(lambda: ckpt.exists() or proc.poll() is not None, 120, poll=0.005)
        delay = float(np.random.default_rng(9).uniform(0.0, 0.3))
        wait_until(lambda: proc.poll() is not None, delay, poll=0.005)  # the random moment
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait(10)
    assert proc.returncode == -signal.SIGKILL, "the run finished before it could be killed"
    assert subprocess.run(_experiment(cut), capture_output=True).returncode == 0
    a_path, b_path = (p / "thesis" / "sqkf" / "seed6" / "tables.npz" for p in (whole, cut))
    config = LearnerConfig(**read_metadata(a_path)["config"])
    a, _ = load_team_arrays(a_path, config)
    b, _ = load_team_arrays(b_path, config)
    for robot_a, robot_b in zip(a, b):
        assert robot_a.keys() == robot_b.keys()
        for name in robot_a:
            np.testing.assert_array_equal(robot_a[name], robot_b[name], err_msg=name)
