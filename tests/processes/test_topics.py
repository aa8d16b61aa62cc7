"""Inspection the ROS 2 way (issue #29 item 3): ``sqkf topic list | echo | hz`` on a live world
of real processes, ``sqkf info`` on a real recording, ``record --topics`` and ``replay --start
--loop``; and the figures as pure functions of what arrived (§6.3's step protocol: one event,
one report per robot and, in SQKF's sequence, one action list per later robot each step)."""

from __future__ import annotations

import json
import signal
import subprocess
import sys

import pytest

from observer.topics import Tally, echo_line, hz_figures, recording_info, topic_key
from protocol.codec import encode
from protocol.models import Pose, RobotId, RobotState
from transport.mcap_log import read_log
from waiting import wait_until

CLI = [sys.executable, "-m", "sqkf"]

# the tests on the live world run one after another on one worker (`make test` hands out groups whole), so the world starts once
ON_THE_LIVE_WORLD = pytest.mark.xdist_group("live-world")


def test_hz_figures_are_the_rate_gaps_jitter_and_bandwidth_of_the_arrivals():
    """Gaps 0.1, 0.3, 0.2 s: rate 3 / 0.6 s, shortest 0.1, longest 0.3, spread their pstdev."""
    figures = hz_figures([(10.0, 100), (10.1, 200), (10.4, 300), (10.6, 400)])
    assert figures is not None
    assert figures.rate == pytest.approx(3 / 0.6)
    assert (figures.min_gap, figures.max_gap) == (pytest.approx(0.1), pytest.approx(0.3))
    assert figures.jitter == pytest.approx(0.0816496580927726)  # pstdev of 0.1, 0.3, 0.2
    assert figures.bandwidth == pytest.approx((200 + 300 + 400) / 0.6)
    assert hz_figures([(1.0, 5)]) is None


def test_a_tally_names_every_schema_seen_on_a_key_with_its_rate():
    tally = Tally()
    state = encode(RobotState(robot_id=0, alive=True, sleeping=False, pose=Pose(x=1, y=2)))
    for _ in range(4):
        tally.add("sqkf/w/robot/0/state", state)
    tally.add("sqkf/w/robot/0/state", encode(RobotId(robot_id=0)))
    tally.add("sqkf/w/env/events", b"\xc1")
    rows = {key: (schema, n, rate) for key, schema, n, rate, _bw in tally.rows(2.0)}
    assert rows["sqkf/w/robot/0/state"] == ("RobotState|RobotId", 5, 2.5)
    assert rows["sqkf/w/env/events"][0] == "(undecodable)"


def test_a_key_is_taken_under_the_world_unless_it_is_a_full_one():
    assert topic_key("lab", "env/events") == "sqkf/lab/env/events"
    assert topic_key("lab", "/robot/*/state") == "sqkf/lab/robot/*/state"
    assert topic_key("lab", "sqkf/other/env/events") == "sqkf/other/env/events"


def test_echo_decodes_a_message_to_one_line_of_json_and_says_why_one_does_not():
    line = json.loads(echo_line("k", encode(RobotId(robot_id=2, round=1, step=7))))
    assert line == {"key": "k", "schema": "RobotId", "v": 1, "data": {"robot_id": 2, "round": 1, "step": 7}}
    bad = json.loads(echo_line("k", b"\x01\x02"))
    assert bad["key"] == "k" and bad["bytes"] == 2 and bad["error"]


@pytest.fixture(scope="module")
def live_world(tmp_path_factory):
    """An env and three SQKF robots as processes, playing long rounds, and a recording of them,
    handed over once the team is at play."""
    from sqkf.harness import LocalSystem

    rec = tmp_path_factory.mktemp("topics") / "run.mcap"
    system = LocalSystem(3, learner="sqkf", rounds=1000, seed=8, max_steps=400, connect_session=False, pace=30,
                         observers=[["record", str(rec), "--topics", "env/events", "--topics", "robot/*/state"]])
    with system:
        # the team plays before any test looks (whichever of the module's tests a worker runs first)
        assert wait_until(lambda: len(system.events("StepEvent")) > 50, 60), "the world never played"
        yield system, rec


def _sqkf(system, *args: str, timeout: float = 60) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*CLI, *args, "--world", system.keys.world, "--connect", system.endpoint],
                          capture_output=True, text=True, timeout=timeout)


@ON_THE_LIVE_WORLD
def test_topic_list_names_each_key_with_its_schemas_and_the_live_services(live_world):
    system, _ = live_world
    done = _sqkf(system, "topic", "list", "--listen", "1.5")
    assert done.returncode == 0, done.stderr
    root = system.keys.root
    lines = {line.split()[0]: line for line in done.stdout.splitlines() if line.startswith("  sqkf/")}
    assert "StepEvent" in lines[f"{root}/env/events"]
    for robot in range(3):
        assert "StepReport" in lines[f"{root}/env/report/{robot}"]
        assert f"{root}/alive/robot/{robot}" in lines
        assert f"{root}/robot/{robot}/rpc/awake_me" in lines
    assert "ActionList" in lines[f"{root}/robot/1/actions"]  # SQKF's sequence: robot 0 hands its list on
    assert f"{root}/env/rpc/add_robot" in lines


@ON_THE_LIVE_WORLD
def test_topic_echo_prints_each_step_event_as_json(live_world):
    system, _ = live_world
    done = _sqkf(system, "topic", "echo", "env/events", "--count", "5")
    assert done.returncode == 0, done.stderr
    rows = [json.loads(line) for line in done.stdout.splitlines()]
    assert len(rows) == 5 and all(r["key"] == f"{system.keys.root}/env/events" for r in rows)
    steps = [r["data"]["step"] for r in rows if r["schema"] == "StepEvent"]
    assert steps and all(b > a for a, b in zip(steps, steps[1:]))  # in order, as the env published them


@ON_THE_LIVE_WORLD
def test_topic_hz_gives_the_step_rate_each_second_and_stops_on_sigint(live_world):
    system, _ = live_world
    proc = subprocess.Popen([*CLI, "topic", "hz", "env/report/0", "--world", system.keys.world,
                             "--connect", system.endpoint], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout is not None
    lines = [proc.stdout.readline() for _ in range(3)]  # one a second
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130 and "stopped by SIGINT" in err
    figures = [line for line in lines if line.startswith(f"{system.keys.root}/env/report/0: rate ")]
    assert figures, lines
    rate = float(figures[-1].split("rate ")[1].split()[0])
    assert rate > 5  # a robot reports each step; the team plays tens of steps a second at least


@ON_THE_LIVE_WORLD
def test_record_topics_keeps_only_those_keys_and_info_tells_what_the_file_holds(live_world):
    system, rec = live_world
    assert system.stop_observers() == [130]
    keys = {m.key for m in read_log(rec)}
    root = system.keys.root
    assert f"{root}/env/events" in keys and f"{root}/robot/0/state" in keys
    assert not any("/report/" in k or "/actions" in k or "/trace/" in k for k in keys)
    info = recording_info(rec)
    messages = list(read_log(rec))
    assert info.world == system.keys.world and info.messages == len(messages)
    assert info.steps == sum(m.schema == "StepEvent" for m in messages)
    assert info.duration == pytest.approx((messages[-1].log_time_ns - messages[0].log_time_ns) / 1e9)
    done = subprocess.run([*CLI, "info", str(rec)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert f"world:     {system.keys.world}" in done.stdout
    assert f"{info.steps} steps" in done.stdout and f"{root}/env/events" in done.stdout


def test_replay_from_a_start_offset_sends_only_what_came_after_it(recording_path):
    """``replay --start S``: the messages logged at least S seconds after the first, in order."""
    from observer.live import run_replay
    from transport.inprocess import InProcessTransport

    messages = list(read_log(recording_path))
    span = (messages[-1].log_time_ns - messages[0].log_time_ns) / 1e9
    start = span / 2
    expected = [m.key for m in messages if m.log_time_ns >= messages[0].log_time_ns + int(start * 1e9)]
    bus, got = InProcessTransport(), []
    bus.subscribe("sqkf/**", lambda k, _p: got.append(k))
    assert run_replay(bus, recording_path, speed=0, start=start) == len(expected)
    assert got == expected and 0 < len(expected) < len(messages)


def test_replay_loop_plays_the_recording_again_until_stopped(recording_path):
    """``replay --loop``: the whole recording, then again from the start, until the stop event."""
    import threading

    from observer.live import run_replay
    from transport.inprocess import InProcessTransport

    keys = [m.key for m in read_log(recording_path)]
    bus, got, stop = InProcessTransport(), [], threading.Event()

    def take(key: str, _payload: bytes) -> None:
        got.append(key)
        if len(got) >= 2 * len(keys) + 3:
            stop.set()

    bus.subscribe("sqkf/**", take)
    sent = run_replay(bus, recording_path, speed=0, loop=True, stop=stop)
    assert sent == len(got) >= 2 * len(keys) + 3
    assert got[:len(keys)] == keys and got[len(keys):2 * len(keys)] == keys
