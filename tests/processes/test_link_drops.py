"""Links that drop (issue #31), on a real partition: the env on host 1 and robots 0-2 on hosts
2-4 of a LAN of network namespaces (sqkf/netlab.py), a host's veth link cut at the switch
mid-round and restored. Thesis §1.2 and §2.8: the team survives the loss of a member, and a
member that comes back plays on. Every case checks that nothing learned is lost and nothing
counted twice: each robot's saved tables equal the env log's steps replayed through a fresh
learner, and its round count the log's."""

from __future__ import annotations

import signal
import time
from pathlib import Path

import numpy as np
import pytest

from env_service.event_log import read_rows
from learning.learners import LearnerConfig
from learning.learners.persistence import load_robot_arrays, read_metadata
from learning.training.from_log import replay_robot
from sqkf.netlab import NetLab, NetLabUnavailable
from robot_agent.process import robot_learner
from waiting import wait_until

ENV_HOST = 1
SEED = 5
ROUNDS = 6


def _robot_host(robot_id: int) -> int:
    return 2 + robot_id


@pytest.fixture
def lan():
    """Five hosts (the env, three robots, one spare); skipped where namespaces cannot be made."""
    lab = NetLab(5)
    try:
        lab.open()
    except NetLabUnavailable as exc:
        pytest.skip(str(exc))
    try:
        yield lab
    finally:
        lab.close()


@pytest.fixture
def lan_system(lan, local_system, tmp_path):
    """``lan_system(**kwargs)``: a paced SQKF team of three on the LAN, each robot saving its tables."""
    def place(who: str) -> tuple[str, ...]:
        return tuple(lan.on(ENV_HOST if who in ("env", "observer") else _robot_host(int(who.split()[1]))))

    def make(robot_args=(), **kwargs):  # type: ignore[no-untyped-def]
        save = tmp_path / "robot{id}.npz"
        options = {"learner": "sqkf", "rounds": ROUNDS, "seed": SEED, "max_steps": 120, "pace": 60.0,
                   "logs": True, "log_level": "INFO", "connect_session": False,
                   "listen": f"tcp/{lan.address(ENV_HOST)}:7447", "place": place, **kwargs}
        return local_system(3, robot_args=["--save", str(save), *robot_args], **options)
    return make


def _steps(system) -> int:
    return len(system.events("StepEvent"))


def _status(system, robot_id: int, alive: bool) -> list[dict]:
    return [r for r in system.event_rows("RobotStatus")
            if r["data"]["robot_id"] == robot_id and r["data"]["alive"] is alive]


def _first_step_with(system, robot_id: int, after: float) -> float | None:
    """When the env first logged a step robot ``robot_id`` pushed in, after wall-clock ``after``."""
    for row in system.event_rows("StepEvent"):
        if row["t"] > after and row["data"]["actions"][robot_id] >= 0:
            return row["t"]
    return None


def _assert_nothing_lost(system, tmp_path: Path) -> None:
    """Each robot's saved tables equal the env log's steps it pushed in, replayed (eq 4.2 and
    the entry filter of §4.2.2, step by step), and its round count is the log's. A robot that
    gave up lists the step it never heard back about; the replay leaves that one out."""
    rows = list(read_rows(system.event_log))
    for i in range(3):
        saved = tmp_path / f"robot{i}.npz"
        meta = read_metadata(saved)
        config = LearnerConfig(**meta["config"])
        learner = robot_learner(config, i, SEED, None)
        replayed = replay_robot(rows, learner, i, [tuple(u) for u in meta.get("unheard_steps", [])])
        assert meta["rounds_trained"] == replayed.rounds, f"robot {i}"
        got, want = load_robot_arrays(saved, config, i), learner.arrays()
        for name in set(want) - {"rng_state"}:  # the exploration stream is not replayed
            np.testing.assert_array_equal(got[name], want[name], err_msg=f"robot {i}: {name}")


def _logs(system) -> str:
    """What every process said (for a failure's message)."""
    robots = [f"--- robot {i}\n{system.robot_output(i).read_text()[-2000:]}" for i in range(3)]
    return "\n".join([f"--- env\n{system.env_output().read_text()[-3000:]}", *robots])


def _said(system, robot_id: int) -> str:
    return system.robot_output(robot_id, 1).read_text()


def _cut_for(lan: NetLab, system, host: int, seconds: float) -> float:
    """Cut ``host`` mid-round for ``seconds``; when the link came back (wall clock)."""
    assert wait_until(lambda: _steps(system) > 40, 60)
    lan.cut(host)
    time.sleep(seconds)  # the outage itself: what is under test is what the processes do meanwhile
    lan.restore(host)
    return time.time()


@pytest.mark.long
@pytest.mark.timeout(240)
def test_a_robot_cut_off_for_3_s_keeps_its_place_and_the_team_pauses_and_goes_on(lan, lan_system, tmp_path):
    """Under Zenoh's 10 s lease nobody is dropped: the team waits for robot 1 and goes on."""
    with lan_system() as system:
        _cut_for(lan, system, _robot_host(1), 3.0)
        assert system.wait_robots(180) == [0, 0, 0]
        assert all(e["actions"][1] >= 0 for e in system.events("StepEvent")), "a step went on without robot 1"
        _assert_nothing_lost(system, tmp_path)


@pytest.mark.long
@pytest.mark.timeout(240)
def test_a_robot_cut_off_just_under_the_lease_steps_again_within_2_s_of_its_link(lan, lan_system, tmp_path):
    """A cut of 8 s keeps robot 1's connection (Zenoh's lease is 10 s), while TCP's
    retransmission timer doubles: left at the kernel's default its next try could come 5 s
    after the link is back. On hosts set up as deploy/sysctl says (back-off capped at 1 s),
    robot 1 pushes again within issue #31's 2 s, in its place in the team."""
    if not lan.rto_capped:
        pytest.skip("this kernel has no net.ipv4.tcp_rto_max_ms (Linux 6.15 and later)")
    with lan_system() as system:
        back = _cut_for(lan, system, _robot_host(1), 8.0)
        assert wait_until(lambda: _first_step_with(system, 1, back) is not None, 30), _logs(system)
        assert _first_step_with(system, 1, back) - back <= 2.0
        assert not _status(system, 1, False), "the env let robot 1 go under its lease"
        assert system.wait_robots(180) == [0, 0, 0]
        _assert_nothing_lost(system, tmp_path)


@pytest.mark.long
@pytest.mark.timeout(240)
def test_a_robot_cut_off_for_15_s_is_let_go_and_rejoins_at_the_next_round(lan, lan_system, tmp_path):
    """Past the lease the env goes on without robot 1 and logs it; robot 1 keeps its tables,
    waits, and when its link is back registers again and plays from the next round."""
    with lan_system() as system:
        back = _cut_for(lan, system, _robot_host(1), 15.0)
        assert _status(system, 1, False), "the env did not let robot 1 go"
        assert wait_until(lambda: _first_step_with(system, 1, back) is not None, 60)
        rejoined = _first_step_with(system, 1, back)
        first_round_back = next(r["data"]["round"] for r in system.event_rows("StepEvent") if r["t"] == rejoined)
        assert all(r["data"]["step"] == 0 for r in system.event_rows("StepEvent")
                   if r["t"] == rejoined), "robot 1 came back mid-round"
        assert system.wait_robots(180) == [0, 0, 0]
        said = _said(system, 1)
        assert said.count("lost the env") == 1 and "answers again" in said and "Traceback" not in said
        env_said = system.env_output().read_text()
        assert "robot 1 left the team" in env_said and f"it plays from round {first_round_back} on" in env_said
        _assert_nothing_lost(system, tmp_path)


def _beyond_the_grace(lan: NetLab, lan_system, tmp_path: Path, grace: float) -> None:
    """Robot 1's link is cut until it gives up."""
    with lan_system(robot_extra={1: ["--link-grace", f"{grace:g}"]}) as system:
        assert wait_until(lambda: _steps(system) > 40, 60)
        lan.cut(_robot_host(1))
        try:
            assert system.robot_procs[1].wait(grace + 30) == 3
        finally:
            lan.restore(_robot_host(1))
        said = _said(system, 1)
        assert f"robot 1: the env did not answer for {grace:g} s (--link-grace {grace:g})" in said
        assert said.count("lost the env") == 1 and "Traceback" not in said
        assert len(read_metadata(tmp_path / "robot1.npz")["unheard_steps"]) <= 1
        assert system.wait_robots(180)[::2] == [0, 0]
        _assert_nothing_lost(system, tmp_path)


@pytest.mark.long
@pytest.mark.timeout(240)
def test_a_robot_cut_off_past_its_link_grace_writes_its_tables_and_exits_3(lan, lan_system, tmp_path):
    """The grace shortened to 8 s (the link stays cut for about 15 s): the robot gives up in one
    line, its tables kept."""
    _beyond_the_grace(lan, lan_system, tmp_path, grace=8.0)


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_a_robot_cut_off_for_70_s_gives_up_after_the_default_60_s_grace(lan, lan_system, tmp_path):
    """The issue's case as it stands: about 70 s without a link, against the default grace."""
    _beyond_the_grace(lan, lan_system, tmp_path, grace=60.0)


@pytest.mark.long
@pytest.mark.timeout(240)
def test_the_env_cut_off_for_15_s_finds_its_whole_team_again(lan, lan_system, tmp_path):
    """The env's host drops: every robot loses it, the env lets them all go; when the link is
    back every robot registers again and the team, whole again, plays its rounds to the end."""
    with lan_system() as system:
        back = _cut_for(lan, system, ENV_HOST, 15.0)
        assert wait_until(lambda: all(_first_step_with(system, i, back) for i in range(3)), 60), _logs(system)
        for i in range(3):  # the lease ran out for each, about 10 s in, or as the link came back
            gone = [r["t"] for r in _status(system, i, False)]
            assert gone and any(r["t"] > gone[0] for r in _status(system, i, True)), f"robot {i}"
        assert system.wait_robots(180) == [0, 0, 0]
        for i in range(3):
            said = _said(system, i)
            assert said.count("lost the env") == 1 and "Traceback" not in said
        _assert_nothing_lost(system, tmp_path)


@pytest.mark.long
@pytest.mark.timeout(240)
def test_the_env_killed_and_restarted_on_its_address_is_rejoined_and_numbers_rounds_on(lan, lan_system, tmp_path):
    """To a robot the env's restart looks like its host dropping: it waits and rejoins. The
    new env goes on from its event log with the next round's number, and answers for the
    interrupted round's steps, so no round is counted twice."""
    with lan_system() as system:
        assert wait_until(lambda: _steps(system) > 40, 60)
        system.env_proc.send_signal(signal.SIGKILL)
        system.env_proc.wait(10)
        system.restart_env()
        assert system.wait_robots(180) == [0, 0, 0]
        runs: dict[str, list[int]] = {}
        for row in system.event_rows("StepEvent"):
            runs.setdefault(row["run"], []).append(row["data"]["round"])
        first, second = runs.values()
        assert min(second) == max(first) + 1
        _assert_nothing_lost(system, tmp_path)
