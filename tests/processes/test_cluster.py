"""`sqkf experiment … --cluster` on a real Ray cluster that the tests start on loopback and stop:
the same files as a local run, a worker killed mid-job costs only the rounds since its last
checkpoint, and a run started again skips what is finished (issue #33; the protocol of §4.3)."""

from __future__ import annotations

import filecmp
import importlib.util
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from learning.training.cluster_local import LocalRayCluster
from waiting import wait_until

# found, not imported: Ray's import is half a second of every collecting worker's CPU
pytestmark = pytest.mark.skipif(importlib.util.find_spec("ray") is None, reason="the cluster extra is not installed")
# the tests on the head run one after another on one worker (`make test` hands out groups whole), so
# that they share one head: each head costs 7 s of CPU to start and keeps polling while it lives
ON_THE_HEAD = pytest.mark.xdist_group("ray-head")

CLI = [sys.executable, "-m", "sqkf"]
SWEEP = ["experiment", "sweep", "learning_rate=0.8,0.3", "--learners", "independent", "--seeds", "0,1", "--untrained",
         "3", "--train", "60", "--trained", "3", "--checkpoint-every", "20", "--no-figures", "--quiet"]


@pytest.fixture(scope="module")
def ray_head():
    with LocalRayCluster(cpus=2) as head:
        yield head


def _run(args: list[str], env: dict[str, str] | None = None, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*CLI, *args], capture_output=True, text=True, env=env, timeout=timeout)


def _same_tree(a: Path, b: Path) -> list[str]:
    """The files that differ (or exist on one side only) between two result folders, byte for byte."""
    cmp = filecmp.dircmp(a, b)
    out = [*cmp.left_only, *cmp.right_only, *cmp.funny_files]
    out += [name for name in cmp.common_files if not filecmp.cmp(a / name, b / name, shallow=False)]
    return out + [f"{sub}/{name}" for sub in cmp.common_dirs for name in _same_tree(a / sub, b / sub)]


def _workers(name: str) -> list[int]:
    """Ray workers running a task named ``name`` (Ray titles the process ``ray::<task name>``)."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                cmd = (entry / "cmdline").read_bytes().split(b"\0")[0].decode(errors="replace")
            except OSError:
                continue
            if cmd.startswith(f"ray::{name}"):
                found.append(int(entry.name))
    return found


@ON_THE_HEAD
@pytest.mark.long
def test_a_sweep_writes_the_same_bytes_locally_with_jobs_and_on_ray(ray_head, tmp_path):
    """rounds.csv, summary.json, the tables and results.md of a 4-job sweep are identical run in one
    process, in two local processes and as Ray tasks (the protocol of §4.3 is deterministic)."""
    one = _run([*SWEEP, "--jobs", "1", "--out", str(tmp_path / "one")])
    two = _run([*SWEEP, "--jobs", "2", "--out", str(tmp_path / "two")])
    ray = _run([*SWEEP, "--cluster", ray_head.address, "--out", str(tmp_path / "ray")], env=ray_head.env)
    for done in (one, two, ray):
        assert done.returncode == 0, done.stderr
    files = sorted(p.name for p in (tmp_path / "ray").rglob("*") if p.is_file())
    assert {"rounds.csv", "summary.json", "tables.npz", "results.md", "job.json"} <= set(files)
    assert _same_tree(tmp_path / "one", tmp_path / "two") == []
    assert _same_tree(tmp_path / "one", tmp_path / "ray") == []


@ON_THE_HEAD
@pytest.mark.long
def test_cluster_auto_joins_the_head_ray_names_and_writes_the_same_bytes(ray_head, tmp_path):
    """--cluster auto (or --cluster alone) joins the cluster Ray finds here: the one RAY_ADDRESS
    names, as `ray start` tells a shell to set it, else the last one started on this machine."""
    local = _run([*SWEEP, "--jobs", "2", "--out", str(tmp_path / "local")])
    auto = _run([*SWEEP, "--cluster", "--out", str(tmp_path / "auto")],
                env={**ray_head.env, "RAY_ADDRESS": ray_head.address})
    assert local.returncode == 0 and auto.returncode == 0, local.stderr + auto.stderr
    assert _same_tree(tmp_path / "local", tmp_path / "auto") == []


def test_cluster_auto_that_cannot_join_is_one_line_at_once(tmp_path):
    """No RAY_ADDRESS: Ray looks for a head running on this machine. With none, or with only a
    head this driver holds no token for (another test's, whose token is its own), the command
    says in one line why it cannot join, exit 2, before any work (and before any progress bar)."""
    # no token of this user's either (~/.ray/auth_token): a head of the machine's own is never joined
    env = {k: v for k, v in os.environ.items() if not k.startswith("RAY_")} | {"TMPDIR": str(tmp_path),
                                                                             "HOME": str(tmp_path)}
    shown = [a for a in SWEEP if a != "--quiet"]
    done = _run([*shown, "--cluster", "auto", "--out", str(tmp_path / "out")], env=env, timeout=60)
    assert done.returncode == 2
    said = done.stderr.strip().splitlines()
    assert len(said) == 1 and said[0].startswith("sqkf experiment: error: --cluster auto: cannot join the Ray "
                                                 "cluster ("), said
    assert not (tmp_path / "out" / "sweep").exists()


@ON_THE_HEAD
@pytest.mark.slow  # Ray Client's proxy starts a server process per driver; on a loaded machine it failed once
def test_a_driver_through_ray_client_writes_the_same_bytes(ray_head, tmp_path):
    """--cluster ray://HEAD:PORT (the driver outside the cluster) gives the files of a local run."""
    local = _run([*SWEEP, "--jobs", "2", "--out", str(tmp_path / "local")])
    client = _run([*SWEEP, "--cluster", ray_head.client_address, "--out", str(tmp_path / "client")], env=ray_head.env)
    assert local.returncode == 0 and client.returncode == 0, local.stderr + client.stderr
    assert _same_tree(tmp_path / "local", tmp_path / "client") == []


@ON_THE_HEAD
@pytest.mark.long
def test_a_worker_killed_mid_job_resumes_from_its_checkpoint_with_the_same_results(ray_head, tmp_path):
    """SIGKILL to the Ray worker training a job, after its first checkpoints: Ray runs the task
    again, it goes on from the last checkpoint (not round 0), and its files equal a local run's."""
    args = ["experiment", "sweep", "learning_rate=0.3", "--seeds", "0", "--untrained", "3", "--train", "300",
            "--trained", "3", "--checkpoint-every", "25", "--no-figures", "--quiet"]
    driver = subprocess.Popen([*CLI, *args, "--cluster", ray_head.address, "--out", str(tmp_path / "ray")],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ray_head.env)
    try:
        ckpt = tmp_path / "ray" / "sweep" / "learning_rate" / "sqkf_learning_rate_0.3" / "seed0" / "checkpoint.ckpt"
        assert wait_until(ckpt.exists, 120), "no checkpoint reached the driver"
        workers = _workers("sqkf job sqkf learning_rate=0.3@0")
        assert len(workers) == 1, workers
        subprocess.run(["kill", "-KILL", str(workers[0])], check=True)
        out, err = driver.communicate(timeout=300)
    finally:
        if driver.poll() is None:
            driver.kill()
    assert driver.returncode == 0, err
    resumed = [line for line in err.splitlines() if "resumed from its checkpoint at train round" in line]
    assert len(resumed) == 1 and int(resumed[0].rsplit(" ", 1)[1]) > 0, err
    assert "its worker was lost" in err
    local = _run([*args, "--jobs", "1", "--out", str(tmp_path / "local")])
    assert local.returncode == 0, local.stderr
    assert _same_tree(tmp_path / "local", tmp_path / "ray") == []


@ON_THE_HEAD
@pytest.mark.long
def test_a_run_stopped_and_started_again_skips_its_finished_jobs(ray_head, tmp_path):
    """Ctrl-C to the driver once a job has finished: exit 130; the same command again runs only the
    jobs left (it says how many it skipped), and the folder ends as a run never stopped."""
    args = [*SWEEP]
    args[2], args[args.index("--seeds") + 1], args[args.index("--train") + 1] = "learning_rate=0.8,0.3,0.1", "0", "200"
    out = tmp_path / "ray"
    driver = subprocess.Popen([*CLI, *args, "--cluster", ray_head.address, "--out", str(out)],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ray_head.env)
    try:
        assert wait_until(lambda: any(out.rglob("job.json")), 180), "no job finished"
        driver.send_signal(signal.SIGINT)
        _, err = driver.communicate(timeout=60)
    finally:
        if driver.poll() is None:
            driver.kill()
    assert driver.returncode == 130, err
    finished = len(list(out.rglob("job.json")))
    again = _run([*args, "--cluster", ray_head.address, "--out", str(out)], env=ray_head.env)
    assert again.returncode == 0, again.stderr
    assert f"{finished} of 3 jobs already finished" in again.stderr
    clean = _run([*args, "--jobs", "2", "--out", str(tmp_path / "clean")])
    assert clean.returncode == 0, clean.stderr
    assert _same_tree(tmp_path / "clean", out) == []


@pytest.mark.parametrize("where", ["local", pytest.param("ray", marks=ON_THE_HEAD)])
def test_a_failed_job_is_named_with_its_learner_and_seed_and_the_others_are_written(where, request, tmp_path):
    """A job whose checkpoint was damaged on disk fails (it is never loaded damaged), its error is
    printed with its learner and seed, the other jobs finish, and the run exits 1."""
    out = tmp_path / "out"
    bad = out / "sweep" / "learning_rate" / "independent_learning_rate_0.3" / "seed1" / "checkpoint.ckpt"
    bad.parent.mkdir(parents=True)
    bad.write_bytes(b"SQKF-CHECKPOINT 1\n" + bytes(40))  # a header, then nothing that matches it
    where_args, env = (["--jobs", "2"], None)
    if where == "ray":
        head = request.getfixturevalue("ray_head")
        where_args, env = ["--cluster", head.address], head.env
    done = _run([*SWEEP, *where_args, "--out", str(out)], env=env)
    assert done.returncode == 1, done.stderr
    said = [line for line in (done.stdout + done.stderr).splitlines() if "failed:" in line]
    assert said[0].startswith("independent learning_rate=0.3@1 (learner independent, seed 1) failed: CheckpointError: "), said
    assert "1 of 4 jobs failed" in done.stdout + done.stderr
    assert len(list(out.rglob("job.json"))) == 3


@ON_THE_HEAD
@pytest.mark.long
def test_a_worker_with_other_code_than_the_driver_refuses_its_job_naming_both(ray_head, tmp_path):
    """A machine of the cluster with another sqkf or numpy could give other numbers, silently:
    each job fails on it, naming the worker's code and the driver's, and nothing is written.
    The driver here believes its sources differ; the workers run this tree as installed."""
    code = ("import sys; import learning.training.cluster as c; "
            "c.code_version = lambda: 'sources 0123456789abcdef, numpy 0.0, Python 0.0'; "
            f"from sqkf.launch import launch; sys.argv = ['sqkf', *{[*SWEEP, '--cluster', ray_head.address, '--out', str(tmp_path)]!r}]; launch()")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=ray_head.env, timeout=300)
    assert done.returncode == 1, done.stderr
    said = [line for line in (done.stdout + done.stderr).splitlines() if "failed:" in line]
    assert len(said) == 4 and "4 of 4 jobs failed (each is named above); the same command" in done.stderr, said
    assert all("CodeMismatch: the worker on 127.0.0.1 runs other code than the driver (sources " in line
               and "where the driver has sources 0123456789abcdef, numpy 0.0, Python 0.0" in line for line in said), said
    assert not list(tmp_path.rglob("job.json"))


def test_a_cluster_address_where_no_head_answers_is_one_line_at_once(tmp_path):
    """Ray waits minutes for a head that is not there; the command says so before any work."""
    from learning.training.cluster_local import free_ports

    done = _run([*SWEEP, "--cluster", f"127.0.0.1:{free_ports(1)[0]}", "--out", str(tmp_path)], timeout=60)
    assert done.returncode == 2
    said = done.stderr.strip().splitlines()
    assert len(said) == 1 and "no Ray head answers there" in said[0], said


def test_an_out_folder_this_process_cannot_write_is_one_line_before_any_work(tmp_path):
    """The driver writes every result and checkpoint, on a cluster too: a folder it cannot write is
    refused first, whatever the cluster."""
    blocked = tmp_path / "file"
    blocked.write_text("")
    done = _run([*SWEEP, "--cluster", "127.0.0.1:1", "--out", str(blocked / "out")], timeout=60)
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [f"sqkf experiment: error: --out {blocked / 'out'}: cannot write "
                                                "there (Not a directory); this process writes every result and "
                                                "checkpoint, on a cluster too"]


def _without_ray(args: list[str]) -> subprocess.CompletedProcess[str]:
    """``sqkf`` in a process where ``import ray`` fails, as on a machine without the extra."""
    code = f"import sys; sys.modules['ray'] = None; from sqkf.launch import launch; sys.argv = ['sqkf', *{args!r}]; launch()"
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)


def test_without_ray_installed_cluster_is_one_line_naming_the_extra(tmp_path):
    """Ray is an optional extra: without it, --cluster says how to get it."""
    done = _without_ray([*SWEEP, "--cluster", "head:6379", "--out", str(tmp_path)])
    assert done.returncode == 2
    assert done.stderr.strip() == "sqkf experiment: error: --cluster: Ray is not installed here: pip install 'sqkf[cluster]'"


def test_without_ray_installed_an_experiment_runs_as_before(tmp_path):
    """Without --cluster nothing imports Ray: the local pool runs the sweep to its results."""
    done = _without_ray([*SWEEP, "--jobs", "2", "--out", str(tmp_path)])
    assert done.returncode == 0, done.stderr
    assert len(list(tmp_path.rglob("job.json"))) == 4
