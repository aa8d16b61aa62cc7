"""The driver of an experiment's jobs (issue #33): one bar over every job, a retried job counted
once, a failed job named with its learner and seed while the others finish, and the job board's
rules for checkpoints a lost worker leaves behind. The backends are stood in for here; the real
pool and a real Ray cluster are in tests/processes/test_cluster.py."""

from __future__ import annotations

import io
import json
from dataclasses import replace
from pathlib import Path

import pytest
from rich.console import Console

from learning.learners import LearnerConfig
from learning.training.cluster import ClusterError, JobBoard, ray_address
from learning.training.experiment import Protocol
from learning.training.runner import Job, JobEvent, _ProgressBar, _drive
from world.config import WorldConfig


def _jobs(tmp_path: Path, n: int) -> list[Job]:
    base = Job("", WorldConfig(), LearnerConfig(kind="sqkf"), Protocol(1, 2, 1))
    return [replace(base, label=f"sqkf@{k}", protocol=replace(base.protocol, seed=k), out=tmp_path / f"s{k}")
            for k in range(n)]


class Scripted:
    """A backend that plays back a list of event batches, one per poll."""

    def __init__(self, batches: list[list[JobEvent]]) -> None:
        self.batches = batches
        self.stopped = self.closed = False

    def start(self, jobs: list[Job]) -> None:
        self.started = [j.label for j in jobs]

    def poll(self, timeout: float) -> list[JobEvent]:
        return self.batches.pop(0) if self.batches else []

    def stop(self) -> None:
        self.stopped = True

    def close(self) -> None:
        self.closed = True


def _done(label: str, seed: int) -> JobEvent:
    summary = {"seed": seed, "_files": {"summary.json": json.dumps({"seed": seed}).encode(), "job.json": b"m"}}
    return JobEvent("done", label, payload=summary)


def test_a_failed_job_is_named_with_its_learner_and_seed_and_the_others_finish(tmp_path):
    """One job's error does not stop the rest; the driver writes each finished job's files."""
    jobs = _jobs(tmp_path, 3)
    backend = Scripted([[JobEvent("started", "sqkf@0"), JobEvent("started", "sqkf@1")],
                        [JobEvent("failed", "sqkf@1", payload="CheckpointError: corrupt")],
                        [_done("sqkf@0", 0)], [JobEvent("started", "sqkf@2"), _done("sqkf@2", 2)]])
    out = io.StringIO()
    results: dict = {}
    errors = _drive(backend, jobs, 0, False, Console(file=out, width=200), results)
    assert errors == ["sqkf@1 (learner sqkf, seed 1) failed: CheckpointError: corrupt"]
    assert errors[0] in out.getvalue()
    assert sorted(results) == ["sqkf@0", "sqkf@2"] and results["sqkf@2"] == {"seed": 2}
    assert (tmp_path / "s2" / "job.json").read_bytes() == b"m"  # the driver wrote the worker's files
    assert backend.closed and not backend.stopped


def test_a_stop_while_jobs_run_stops_the_backend(tmp_path):
    """Ctrl-C in the driver: no worker trains on (the checkpoints are in their folders)."""
    class Interrupting(Scripted):
        def poll(self, timeout: float) -> list[JobEvent]:
            raise KeyboardInterrupt

    backend = Interrupting([])
    with pytest.raises(KeyboardInterrupt):
        _drive(backend, _jobs(tmp_path, 1), 0, False, Console(file=io.StringIO()), {})
    assert backend.stopped


def test_a_retried_job_counts_its_rounds_once_on_the_one_bar(tmp_path):
    """Its worker lost after 3 of its 4 rounds, the job starts again: the bar goes back by 3, and a
    job that ends counts all of its rounds."""
    jobs = _jobs(tmp_path, 2)
    bar = _ProgressBar(jobs, 0, False, Console(file=io.StringIO()))
    assert bar.started("sqkf@0") is False
    bar.progress("sqkf@0", 3)
    assert bar.started("sqkf@0") is True  # again: a retry
    bar.progress("sqkf@0", 1)
    assert bar.display.tasks[0].completed == 1
    bar.ended("sqkf@0", ok=True)
    assert bar.display.tasks[0].completed == 4 and bar.display.tasks[0].total == 8
    assert "1 done · 0 running · 0 failed · 1 queued" in bar.display.tasks[0].description


def test_the_board_keeps_a_lost_workers_last_checkpoint_for_its_retry():
    """The board holds the newest checkpoint per job and hands the driver each note once."""
    board = JobBoard()
    board.seed("a@0", b"from disk")
    assert board.load("a@0") == b"from disk"
    board.save("a@0", b"newer")
    board.note("progress", "a@0", 5)
    assert board.load("a@0") == b"newer" and board.load("b@0") is None
    assert board.drain() == [("checkpoint", "a@0", 0, b"newer"), ("progress", "a@0", 5, None)]
    assert board.drain() == []
    board.forget("a@0")
    assert board.load("a@0") is None


@pytest.mark.parametrize("given", ["head:6379", "10.0.0.5:6379", "auto", "ray://head:10001"])
def test_a_cluster_address_is_taken_as_given(given):
    """The three forms of --cluster: a head's HOST:PORT, Ray Client's ray://, and auto."""
    assert ray_address(given) == given


@pytest.mark.parametrize("given", ["head", "head:", ":6379", "head:port", "head:70000"])
def test_a_malformed_cluster_address_is_refused_in_one_line(given):
    """Refused before any work, naming the forms it takes."""
    with pytest.raises(ClusterError, match="expected auto, ray://HOST:PORT or HOST:PORT"):
        ray_address(given)
