"""A job's folder: results written by the driver alone, the marker last, so that a run started
again knows a finished job (issue #33) and reads its summary back unchanged (§4.3's protocol)."""

from __future__ import annotations

import io
import json
import zipfile

import numpy as np

from learning.learners import LearnerConfig
from learning.training.experiment import Protocol, job_marker, run_protocol
from learning.training.job_files import CHECKPOINT, MARKER, FolderCheckpoints, finished_summary, write_results
from transport.npz import npz_bytes
from world.config import WorldConfig


def test_the_same_arrays_make_the_same_archive_bytes_at_any_time():
    """Two archives of equal arrays are equal byte for byte (numpy's own stamps the clock in)."""
    rng = np.random.default_rng(3)
    arrays = {"q": rng.normal(size=(4, 5)), "n": np.arange(7, dtype=np.int32)}
    first = npz_bytes(arrays, compress=True)
    again = npz_bytes({k: v.copy() for k, v in arrays.items()}, compress=True)
    assert first == again
    with np.load(io.BytesIO(first), allow_pickle=False) as data:
        assert np.array_equal(data["q"], arrays["q"]) and data["n"].dtype == np.int32
    assert {i.date_time for i in zipfile.ZipFile(io.BytesIO(first)).infolist()} == {(1980, 1, 1, 0, 0, 0)}


def test_the_marker_is_written_after_every_result_and_the_checkpoint_then_goes(tmp_path, monkeypatch):
    """A crash between two writes leaves a folder without its marker: never taken for finished."""
    import learning.training.job_files as job_files

    FolderCheckpoints(tmp_path).save(b"progress")
    written: list[str] = []
    real = job_files.atomic_write_bytes

    def spy(path, data):  # type: ignore[no-untyped-def]
        written.append(path.name)
        real(path, data)

    monkeypatch.setattr(job_files, "atomic_write_bytes", spy)
    write_results(tmp_path, {MARKER: b"m", "summary.json": b"{}", "rounds.csv": b"r"})
    assert written[-1] == MARKER and sorted(written) == sorted([MARKER, "summary.json", "rounds.csv"])
    assert not (tmp_path / CHECKPOINT).exists()


def test_a_finished_job_is_known_by_its_marker_and_another_configuration_is_not(tmp_path):
    """The summary a job wrote is read back as it was returned; another learner's marker (or none)
    means the job runs again."""
    world, learner, protocol = WorldConfig(max_steps=200), LearnerConfig(kind="independent"), Protocol(2, 4, 2, seed=5)
    summary = run_protocol(world, learner, protocol, tmp_path)
    summary.pop("_results")
    assert finished_summary(tmp_path, job_marker(world, learner, protocol)) == json.loads(json.dumps(summary))
    other = job_marker(world, LearnerConfig(kind="team"), protocol)
    assert finished_summary(tmp_path, other) is None
    (tmp_path / MARKER).unlink()
    assert finished_summary(tmp_path, job_marker(world, learner, protocol)) is None


def test_optimal_bounds_are_part_of_what_a_job_is():
    """steps ÷ optimal changes a summary: a job run without bounds is not the job with them."""
    world, learner, protocol = WorldConfig(), LearnerConfig(kind="sqkf"), Protocol(seed=1)
    assert job_marker(world, learner, protocol, None) != job_marker(world, learner, protocol, [10, None])


def test_a_protocol_handing_its_files_to_a_driver_writes_nothing_itself(tmp_path):
    """With a checkpoint store and no folder, a worker's run returns its result files (the driver
    writes them) and keeps its checkpoints in the store."""

    class Store:
        where = "a test's store"

        def __init__(self) -> None:
            self.saved: list[bytes] = []

        def load(self) -> bytes | None:
            return self.saved[-1] if self.saved else None

        def save(self, data: bytes) -> None:
            self.saved.append(data)

    store = Store()
    summary = run_protocol(WorldConfig(max_steps=200), LearnerConfig(kind="independent"),
                           Protocol(1, 6, 1, seed=2, checkpoint_every=3), None, checkpoints=store)
    assert len(store.saved) == 2  # after training rounds 3 and 6
    assert set(summary["_files"]) == {"rounds.csv", "summary.json", "tables.npz", "tables.json", MARKER}
    assert json.loads(summary["_files"]["summary.json"])["seed"] == 2
    assert list(tmp_path.iterdir()) == []


def test_a_checkpoint_left_beside_a_finished_job_goes_when_a_run_started_again_skips_it(tmp_path):
    """A Ctrl-C between a job's marker and its checkpoint's removal leaves both (§4.3's protocol
    run as jobs, issue #33): the run started again reads the job back without running it, and its
    folder ends as that of a run never stopped."""
    from learning.training.runner import Job, run_jobs

    world, learner, protocol = WorldConfig(max_steps=200), LearnerConfig(kind="independent"), Protocol(2, 4, 2, seed=5)
    run_protocol(world, learner, protocol, tmp_path)
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    FolderCheckpoints(tmp_path).save(b"progress the stop left")
    summaries = run_jobs([Job("iq", world, learner, protocol, tmp_path)], workers=1, show_progress=False)
    assert summaries["iq"]["seed"] == 5
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before
