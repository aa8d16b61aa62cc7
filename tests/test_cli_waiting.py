"""Processes that wait and explain (issue #19): a robot or an observer started before the env
waits for it, bounded, with a line saying what it waits for, and a mistake ends in one line
and exit code 2 rather than a traceback. The thesis's robots are started one per machine
(§6.3), in whatever order their operators get to them."""

from __future__ import annotations

import socket
import subprocess
import sys

import pytest

CLI = [sys.executable, "-m", "robot_agent.cli"]


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def _said(done: subprocess.CompletedProcess[str]) -> str:
    return " ".join((done.stdout + done.stderr).split())


@pytest.mark.parametrize("command", [["robot", "--id", "0", "--team-timeout", "1"], ["monitor", "--wait", "1"],
                                     ["record", "out.mcap", "--wait", "1"]], ids=lambda c: c[0])
def test_with_no_env_a_process_waits_its_bound_then_says_so_in_one_line(command, tmp_path):
    """Nothing listens at the endpoint: after the wait, exit 2 and one line naming the endpoint."""
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    done = subprocess.run([*CLI, *command, "--connect", endpoint], capture_output=True, text=True, timeout=60,
                          cwd=tmp_path)
    said = _said(done)
    assert done.returncode == 2
    assert f"waiting up to 1 s" in said and f"nothing answered at {endpoint} within 1 s" in said
    assert "Traceback" not in said and "ZError" not in said


def test_a_robot_id_outside_the_team_is_refused_in_one_line():
    """`--id 3` of a 3-robot team (ids 0..2, §3.5's sequence positions): exit 2, one line, no IndexError."""
    done = subprocess.run([*CLI, "robot", "--id", "3", "--robots", "3"], capture_output=True, text=True, timeout=60)
    said = _said(done)
    assert done.returncode == 2 and "--id 3: a 3-robot world has robots 0..2" in said
    assert "Traceback" not in said


def test_robots_started_before_the_env_wait_for_it_and_play(tmp_path):
    """Three robots started first, the env 3 s later on the endpoint they wait for: they join
    and play their round (exit 0), as ROS 2 nodes wait for their peers."""
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    world = ["--world", "early", "--robots", "3", "--max-steps", "20", "--seed", "0"]
    robots = [subprocess.Popen([*CLI, "robot", "--id", str(i), "--rounds", "1", "--connect", endpoint,
                                "--team-timeout", "60", *world], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True) for i in range(3)]
    env = None
    try:
        try:
            robots[0].wait(3)  # nothing to join yet: they must still be waiting
        except subprocess.TimeoutExpired:
            pass
        assert all(r.poll() is None for r in robots)
        env = subprocess.Popen([*CLI, "env", "--listen", endpoint, *world], stdout=subprocess.PIPE, text=True)
        codes = [r.wait(120) for r in robots]
    finally:
        for r in robots:
            if r.poll() is None:
                r.kill()
        if env is not None:
            env.terminate()
            env.wait(20)
    assert codes == [0, 0, 0]


def test_sqkf_version_prints_the_installed_version():
    """`sqkf --version`: the package's version, as every command-line tool gives it."""
    from importlib.metadata import version

    done = subprocess.run([*CLI, "--version"], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and done.stdout.strip() == f"sqkf {version('sqkf')}"


@pytest.fixture(scope="module")
def tables(tmp_path_factory) -> str:
    """A 3-robot SQKF team's tables after 3 short training rounds (§6.4: what robots load)."""
    out = str(tmp_path_factory.mktemp("tables") / "t.npz")
    subprocess.run([*CLI, "train", "--learner", "sqkf", "--rounds", "3", "--max-steps", "50", "--out", out],
                   check=True, capture_output=True, timeout=300)
    return out


def test_evaluate_refuses_a_team_size_its_tables_were_not_trained_for(tables):
    """`--robots 4` with a 3-robot team's tables: exit 2, one line naming both sizes, instead of being ignored."""
    done = subprocess.run([*CLI, "evaluate", "--tables", tables, "--robots", "4", "--rounds", "1"],
                          capture_output=True, text=True, timeout=120)
    said = _said(done)
    assert done.returncode == 2 and "--robots 4" in said and "3-robot team" in said and "Traceback" not in said


def test_evaluate_caps_rounds_at_the_max_steps_given(tables):
    """`--max-steps 7` wins over the tables' world: every evaluated round stops at 7 steps or fewer."""
    done = subprocess.run([*CLI, "evaluate", "--tables", tables, "--max-steps", "7", "--rounds", "2"],
                          capture_output=True, text=True, timeout=300)
    rows = [line for line in done.stdout.splitlines() if "trained" in line]
    assert done.returncode == 0 and rows
    cells = [c.strip() for c in rows[0].split("│")]
    assert float(cells[5]) <= 7  # steps mean


def test_an_env_on_a_port_already_taken_says_so_in_one_line(local_system):
    """A second `sqkf env --listen` on the first one's port: exit 2 and one line, not a Zenoh traceback."""
    with local_system(3, start_robots=False, connect_session=False) as system:
        done = subprocess.run([*CLI, "env", "--listen", system.endpoint, "--world", "other"], capture_output=True,
                              text=True, timeout=60)
    said = _said(done)
    assert done.returncode == 2 and f"listening on {system.endpoint}" in said and "Address already in use" in said
    assert "Traceback" not in said
