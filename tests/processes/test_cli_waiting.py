"""Processes that wait and explain (issue #19): a robot or an observer started before the env
waits for it, bounded, with a line saying what it waits for, and a mistake ends in one line
and exit code 2 rather than a traceback. The thesis's robots are started one per machine
(§6.3), in whatever order their operators get to them."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

from ports import free_port

CLI = [sys.executable, "-m", "sqkf"]


def _said(done: subprocess.CompletedProcess[str]) -> str:
    return " ".join((done.stdout + done.stderr).split())


@pytest.mark.parametrize("command", [["robot", "--id", "0", "--team-timeout", "1"], ["monitor", "--wait", "1"],
                                     ["record", "out.mcap", "--wait", "1"]], ids=lambda c: c[0])
def test_with_no_env_a_process_waits_its_bound_then_says_so_in_one_line(command, tmp_path):
    """Nothing listens at the endpoint: after the wait, exit 2 and one line naming the endpoint."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    done = subprocess.run([*CLI, *command, "--connect", endpoint], capture_output=True, text=True, timeout=60,
                          cwd=tmp_path)
    said = _said(done)
    assert done.returncode == 2
    assert "waiting up to 1 s" in said and f"nothing answered at {endpoint} within 1 s" in said
    assert "Traceback" not in said and "ZError" not in said


def test_a_robot_id_outside_the_team_is_refused_in_one_line():
    """`--id 3` of a 3-robot team (ids 0..2, §3.5's sequence positions): exit 2, one line, no IndexError."""
    done = subprocess.run([*CLI, "robot", "--id", "3", "--robots", "3"], capture_output=True, text=True, timeout=60)
    said = _said(done)
    assert done.returncode == 2 and "--id 3: a 3-robot world has robots 0..2" in said
    assert "Traceback" not in said


# tests that share a module's fixture go to one worker together (`make test` hands out groups whole),
# so that the env and the tables are made once
ON_THE_ENV_OF_THREE = pytest.mark.xdist_group("env-of-three")
WITH_THE_TABLES = pytest.mark.xdist_group("trained-tables")


@pytest.fixture(scope="module")
def env_of_three():
    """A 3-robot env on a free loopback port: its endpoint and world."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    env = subprocess.Popen([*CLI, "env", "--listen", endpoint, "--world", "three", "--robots", "3"],
                           stdout=subprocess.PIPE, text=True)
    assert env.stdout is not None and env.stdout.readline().startswith("READY")
    yield endpoint
    env.terminate()
    env.wait(20)
    env.stdout.close()


@ON_THE_ENV_OF_THREE
@pytest.mark.parametrize("robot", [["--id", "3", "--robots", "4"], ["--id", "1", "--robots", "4"],
                                   ["--id", "1", "--robots", "2"]], ids=["outside", "larger", "smaller"])
def test_a_robot_started_for_another_team_size_is_refused_in_one_line(robot, env_of_three):
    """The env runs a team of 3 (§3.5's sequence of robots 0..2): a robot started for 4 or 2
    is told so at once (exit 2), instead of finding nobody or waiting for robots that never come."""
    done = subprocess.run([*CLI, "robot", *robot, "--world", "three", "--connect", env_of_three,
                           "--team-timeout", "30"], capture_output=True, text=True, timeout=60)
    said = _said(done)
    assert done.returncode == 2, said
    assert "runs a team of 3 (robots 0..2)" in said and "start it with --robots 3" in said
    assert "Traceback" not in said and "unreachable" not in said


def test_a_robot_does_not_offer_the_step_cap_the_env_owns():
    """`--max-steps` is the env's (§3.4: the env ends a round); `sqkf robot` refuses it as unknown."""
    done = subprocess.run([*CLI, "robot", "--id", "0", "--max-steps", "5"], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 2 and "unrecognized arguments: --max-steps 5" in done.stderr
    assert "--max-steps" not in subprocess.run([*CLI, "robot", "--help"], capture_output=True, text=True,
                                               timeout=60).stdout


def test_robots_started_before_the_env_wait_for_it_and_play(tmp_path):
    """Three robots started first, the env 3 s later on the endpoint they wait for: they join
    and play their round (exit 0), as ROS 2 nodes wait for their peers."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    world = ["--world", "early", "--robots", "3", "--seed", "0"]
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
        env = subprocess.Popen([*CLI, "env", "--listen", endpoint, *world, "--max-steps", "20"], stdout=subprocess.PIPE, text=True)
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


@WITH_THE_TABLES
def test_evaluate_refuses_a_team_size_its_tables_were_not_trained_for(tables):
    """`--robots 4` with a 3-robot team's tables: exit 2, one line naming both sizes, instead of being ignored."""
    done = subprocess.run([*CLI, "evaluate", "--tables", tables, "--robots", "4", "--rounds", "1"],
                          capture_output=True, text=True, timeout=120)
    said = _said(done)
    assert done.returncode == 2 and "--robots 4" in said and "3-robot team" in said and "Traceback" not in said


@WITH_THE_TABLES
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


def test_sqkf_run_refuses_a_team_its_learner_cannot_play_before_starting_anything():
    """SQKF's robots take distinct actions (§4.2), so 7 robots cannot share Fig 3.16's 6:
    one line, exit 2, before any training or process starts."""
    done = subprocess.run([*CLI, "run", "--robots", "7"], capture_output=True, text=True, timeout=60)
    said = _said(done)
    assert done.returncode == 2 and "7 robots need at least 7 actions" in said
    assert said.count("need at least") == 1 and "training" not in said and "Traceback" not in said


def test_the_env_logs_joins_rounds_and_departures_in_one_format():
    """Like a ROS 2 node's INFO lines: each robot registering, the team assembling, the round
    ending (§2.8: robots join and leave; the round ends at the goal or the cap), each robot leaving,
    and a malformed request as a WARNING; every line ``time LEVEL logger: message``."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    world = ["--world", "logs", "--robots", "3", "--seed", "0"]
    env = subprocess.Popen([*CLI, "env", "--listen", endpoint, *world, "--max-steps", "15", "--log-level", "info"],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert env.stdout is not None and env.stdout.readline().startswith("READY")
        robots = [subprocess.Popen([*CLI, "robot", "--id", str(i), "--connect", endpoint, *world],
                                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for i in range(3)]
        assert [r.wait(120) for r in robots] == [0, 0, 0]
        from transport.zenoh_session import ZenohTransport

        probe = ZenohTransport.open("client", connect=[endpoint])
        try:
            probe.request("sqkf/logs/env/rpc/set_box_pose", b"\xc1 not msgpack", 5.0)
        finally:
            probe.close()
    finally:
        env.terminate()
        _, err = env.communicate(timeout=30)
    lines = err.splitlines()
    line = r"\d\d:\d\d:\d\d\.\d{3} (INFO|WARNING) [\w.]+: "  # the time of day: a journal adds the date
    said = [x for x in lines if re.match(line, x)]
    assert any(re.search(r"INFO env_service\.service: robot 2 registered \(\d of 3 registered\)", x) for x in said)
    assert any("the team of 3 is assembled" in x for x in said)
    assert any(re.search(r"round 0 ended: (goal reached|step cap) after \d+ steps, reward sum -?\d", x) for x in said)
    assert sum("left the team" in x for x in said) == 3
    assert any("WARNING transport.rpc: set_box_pose: refused a malformed request" in x for x in said)
