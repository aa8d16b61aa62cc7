"""SIGINT and SIGTERM end every command the same way (issue #29 item 1): one line that names the
signal, exit code 128 + its number, no traceback, no process left behind, and a robot's
``--save`` tables written before it goes (thesis §6.4: what a robot learned is kept)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from learning.learners.persistence import read_metadata
from ports import free_port
from waiting import wait_until
from repo_paths import PROCS

CLI = [sys.executable, "-m", "sqkf"]


def _children(pid: int) -> list[int]:
    try:
        return [int(c) for c in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except FileNotFoundError:
        return []


def _gone(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()[0]
    except FileNotFoundError:
        return True
    return state in ("Z", "X")


def _described(pid: int) -> str:
    """A process as a failure message names it: its pid, state, parent and command line."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()
        cmd = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace").strip()
    except FileNotFoundError:
        return f"{pid} (gone)"
    return f"{pid} {stat[0]} ppid {stat[1]}: {cmd}"


def _said(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.strip()]


def test_sigint_mid_round_ends_a_robot_with_130_and_its_tables_saved(local_system, tmp_path):
    """Ctrl-C on one robot mid-round: it leaves the team at once, writes its --save tables
    (atomically, loadable), says one line naming SIGINT and exits 130; no traceback."""
    save = tmp_path / "robot-1.npz"
    with local_system(3, learner="sqkf", rounds=1000, seed=6, max_steps=5000, logs=True, pace=100,
                      robot_extra={1: ["--save", str(save)]}) as system:
        assert wait_until(lambda: len(system.events("StepEvent")) > 30, 60), "the team never played"
        system.robot_procs[1].send_signal(signal.SIGINT)
        code = system.robot_procs[1].wait(20)
        out = system.robot_output(1).read_text()
    assert code == 130, out
    assert "Traceback" not in out
    assert [line for line in _said(out) if "stopped by" in line] == ["sqkf robot: stopped by SIGINT"]
    meta = read_metadata(save)
    assert meta["robot"] == 1 and meta["rounds_trained"] >= 0


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_at_a_seeded_moment_of_start_up_is_one_line_and_128_plus_its_number(signum):
    """A command stopped while it still imports, or once it runs (here `sqkf train`, which does
    not wait for a signal but is cut where it stands): one line, no traceback."""
    # from 0.6 s: before that, on a loaded machine, the interpreter itself may still be importing `site`, where
    # CPython, not our code, meets the signal ("init_import_site", exit 1)
    moments = np.random.default_rng(29 + signum).uniform(0.6, 2.5, size=2)
    for at in moments:
        proc = subprocess.Popen([*CLI, "train", "--rounds", "100000", "--out", os.devnull + ".npz"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        time.sleep(at)  # the moment itself is the test input
        proc.send_signal(signum)
        out, err = proc.communicate(timeout=60)
        assert proc.returncode == 128 + signum, (at, out, err)
        assert "Traceback" not in out + err
        assert _said(err) == [f"sqkf{' train' if 'train' in err else ''}: stopped by {signal.Signals(signum).name}"]


def _of_world(world: str) -> list[int]:
    """Live processes whose command line names ``world`` (a run's env and robots, wherever they are)."""
    found = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit() or int(proc.name) == os.getpid():
            continue
        try:
            cmd = (proc / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if world.encode() in cmd and not _gone(int(proc.name)):
            found.append(int(proc.name))
    return found


@pytest.mark.parametrize("after", [1, 2, 4], ids=["env-starting", "a-robot-starting", "all-playing"])
def test_ctrl_c_on_sqkf_run_stops_every_process_it_started_in_one_line(after):
    """`sqkf run` with its env and three robots: Ctrl-C (SIGINT to the terminal's process group)
    reaches only `sqkf run`, which stops them all, whether it comes as the env starts, as a robot
    starts, or once all play; one line, exit 130, and no process of the run left behind."""
    world = f"ctrlc{after}x{os.getpid()}"
    proc = subprocess.Popen([*CLI, "run", "--train", "0", "--rounds", "1000", "--max-steps", "5000", "--world", world],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        assert wait_until(lambda: len(_children(proc.pid)) >= after, 60, poll=0.001), \
            "sqkf run did not start its processes"
        os.killpg(proc.pid, signal.SIGINT)  # what a terminal does on Ctrl-C
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, out + err
    assert "Traceback" not in out + err
    assert _said(err) == ["sqkf run: stopped by SIGINT"]
    assert wait_until(lambda: not _of_world(world), 10), \
        f"a process of the run was left behind: {[_described(pid) for pid in _of_world(world)]}"


@pytest.mark.parametrize("where", ["callback", "swallowed"])
def test_an_interrupt_lost_on_its_way_is_delivered_again_in_one_line(where):
    """Python drops an exception raised inside a ctypes callback (numba's cache loader is one), and
    a C extension may swallow it (numpy.random's module init does): the signal is delivered again,
    so the command still stops in one line, 130, and not by the 10 s grace period."""
    started = time.monotonic()
    done = subprocess.run([sys.executable, str(PROCS / "lost_interrupt.py"), where],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 130, done.stderr
    assert "lost" in done.stdout  # the first interrupt was indeed lost, and the program ran on
    assert _said(done.stderr) == [f"{where}: stopped by SIGINT"]
    assert time.monotonic() - started < 10, "ended by the grace period, not by the stop"


@pytest.mark.parametrize("after", [1, 2, 3], ids=["tracker-starting", "a-worker-starting", "workers-training"])
def test_ctrl_c_on_an_experiment_stops_its_workers_in_one_line(tmp_path, after):
    """`sqkf experiment` trains in worker processes: Ctrl-C to the whole process group stops
    the parent, which stops every worker (their checkpoints are atomic); one line, exit 130,
    whether it comes as multiprocessing's resource tracker starts, as a worker starts, or once
    both train."""
    proc = subprocess.Popen([*CLI, "experiment", "thesis", "--learners", "independent", "--untrained", "5",
                             "--train", "100000", "--trained", "5", "--seeds", "0,1", "--out", str(tmp_path), "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        assert wait_until(lambda: len(_children(proc.pid)) >= after, 60, poll=0.001), "no process started"
        started = _children(proc.pid)  # multiprocessing's resource tracker, then the two workers
        os.killpg(proc.pid, signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, out + err
    assert _said(err) == ["sqkf experiment: stopped by SIGINT"]
    assert wait_until(lambda: all(_gone(pid) for pid in started), 10), "a worker was left behind"


_SPAWN_IN_THE_WINDOW = r"""
import multiprocessing as mp, signal, sys
sys.path[:0] = [sys.argv[1]]
from learning.training.runner import _spawned_without_ctrl_c

def report(q):
    q.put(signal.SIGINT in signal.pthread_sigmask(signal.SIG_BLOCK, []))

if __name__ == "__main__":
    ctx = mp.get_context("spawn")
    with _spawned_without_ctrl_c():
        q = ctx.Queue()  # the first queue of the process: it starts multiprocessing's resource tracker
        worker = ctx.Process(target=report, args=(q,))
        worker.start()
    print("worker born with SIGINT blocked:", q.get(timeout=60))
    worker.join()
"""


def test_a_worker_spawned_after_the_resource_tracker_starts_is_born_with_ctrl_c_blocked(tmp_path):
    """The experiment's workers are born with SIGINT blocked, so a Ctrl-C to the process group
    while one still starts cannot break its start-up into a traceback (the one line above). The
    resource tracker's own start unblocks SIGINT in the thread that starts it; the window starts
    it first, so a worker spawned after it in the same window is born blocked all the same."""
    script = tmp_path / "spawn_in_the_window.py"
    script.write_text(_SPAWN_IN_THE_WINDOW)
    done = subprocess.run([sys.executable, str(script), str(Path(__file__).resolve().parents[2])],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "worker born with SIGINT blocked: True"


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_a_robot_still_waiting_for_its_env_stops_at_once_in_one_line(signum):
    """A robot started before its env waits for it (up to ``--team-timeout``) inside zenoh's
    open, where no signal handler runs; it waits in slices and looks at the stop between them, so
    a stop ends it within a second, not at the wait's end: one line, 128 + the signal's number."""
    world = f"early{signum}x{os.getpid()}"
    proc = subprocess.Popen([*CLI, "robot", "--id", "0", "--connect", f"tcp/127.0.0.1:{free_port()}", "--world", world],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stderr is not None
        assert "waiting up to" in proc.stderr.readline(), "the robot did not say it waits for its env"
        proc.send_signal(signum)
        sent = time.monotonic()
        out, err = proc.communicate(timeout=30)
        took = time.monotonic() - sent
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 128 + signum, out + err
    assert _said(err) == [f"sqkf robot: stopped by {signal.Signals(signum).name}"]
    assert took < 5, f"the stop took {took:.1f} s: the robot waited on for its env"
