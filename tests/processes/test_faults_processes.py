"""Fault tolerance across real processes (issue #9 item 1; thesis §1.2 and §2.8: the
distributed design's case is that the team survives the loss of a member). A robot killed
with SIGKILL leaves the team within a second, the sequence re-forms from the robots that
remain, and the robot started again rejoins; a restarted env is found and re-registered
with by every robot, without a manual step."""

from __future__ import annotations

import signal
import time

import pytest

from readers import rendered_text
from waiting import wait_until


def _status_rows(system, robot_id: int, alive: bool) -> list[dict]:
    return [r for r in system.event_rows("RobotStatus")
            if r["data"]["robot_id"] == robot_id and r["data"]["alive"] is alive]


@pytest.mark.long
def test_a_killed_robot_leaves_the_sequence_and_rejoins_when_started_again(local_system):
    """§2.8: kill −9 robot 1 of an SQKF team mid-round → the env marks it dead at once (its
    liveliness token goes with its socket; the bound is 3 s, well inside Zenoh's 10 s lease),
    the following steps are taken by robots 0 and 2 alone (robot 2 takes its list from robot
    0 or rebuilds it from the env), and robot 1 started again takes part in later steps (the
    env's named variant ``--rejoin-at step``; by default it would play from the next round)."""
    with local_system(3, learner="sqkf", rounds=1, seed=3, max_steps=3000, env_args=["--rejoin-at", "step"]) as system:
        assert wait_until(lambda: len(system.events("StepEvent")) > 50, 60)
        killed_at = time.time()
        system.robot_procs[1].send_signal(signal.SIGKILL)
        system.robot_procs[1].wait(10)
        assert wait_until(lambda: _status_rows(system, 1, False), 5)
        marked = _status_rows(system, 1, False)[0]["t"]
        assert marked - killed_at < 3.0

        def steps_without_1() -> list[dict]:
            return [s for s in system.events("StepEvent") if s["members"] == [0, 2]]
        assert wait_until(lambda: len(steps_without_1()) >= 20, 30)
        assert all(s["actions"][1] == -1 for s in steps_without_1())  # the dead robot pushed nothing
        assert all(s["actions"][0] >= 0 and s["actions"][2] >= 0 for s in steps_without_1())

        restarted_at = time.time()
        system.restart_robot(1, rounds=1)

        def steps_with_1_again() -> list[dict]:
            return [r["data"] for r in system.event_rows("StepEvent") if r["t"] > restarted_at
                    and r["data"]["members"] == [0, 1, 2] and r["data"]["actions"][1] >= 0]
        assert wait_until(lambda: len(steps_with_1_again()) >= 5, 60)
        assert system.wait_robots(240) == [0, 0, 0]
        assert len(system.events("RoundEvent")) == 1  # the round the team finished with robot 1 back


def test_robots_register_again_with_a_restarted_env_and_play_on(local_system):
    """An env killed mid-round and started again on its endpoint: every robot notices (its
    token went), waits for the new env, registers again and finishes its rounds."""
    with local_system(3, learner="independent", rounds=3, seed=2, max_steps=200) as system:
        assert wait_until(lambda: len(system.events("StepEvent")) > 30, 60)
        system.env_proc.send_signal(signal.SIGKILL)
        system.env_proc.wait(10)
        restarted_at = time.time()
        system.restart_env()
        assert wait_until(lambda: any(r["t"] > restarted_at for r in system.event_rows("StepEvent")), 60)
        assert system.wait_robots(240) == [0, 0, 0]
        after = [r for r in system.event_rows("RoundEvent") if r["t"] > restarted_at]
        assert after, "the new env saw no round end"


def _lossy(p: float) -> list[str]:
    spec = f"drop={p},delay={p},duplicate={p},reorder={p},delay_ms=10"
    return ["--faults", spec, "--rpc-timeout", "0.25", "--rpc-retries", "12", "--wait-timeout", "0.25"]


@pytest.mark.long
@pytest.mark.parametrize("loss,steps", [(0.01, 60), (0.05, 40), (0.20, 20)])
def test_rounds_end_over_a_lossy_link_and_the_monitor_shows_the_retries(local_system, tmp_path, loss, steps):
    """§1.2's unreliable channel: every process (env and robots) loses, delays, duplicates and
    reorders the given fraction of what it sends. No deadlock: every round ends at its cap,
    the robots exit cleanly, and the repeated calls they counted reach the monitor (the
    robot table of a screen drawn from a recording of the run)."""
    from observer.live import view_of_recording
    from observer.screen import screen

    recording = tmp_path / "lossy.mcap"
    with local_system(3, learner="sqkf", rounds=2, seed=11, max_steps=steps, robot_args=_lossy(loss),
                      env_args=_lossy(loss)[:6], observers=[["record", str(recording)]], logs=True) as system:
        codes = system.wait_robots(300)
        said = "\n".join(system.robot_output(i).read_text()[-1500:] for i in range(3))
        assert codes == [0, 0, 0], said
        rounds = system.events("RoundEvent")
        assert [r["steps"] for r in rounds] == [steps, steps], said
        assert system.stop_observers() == [130]  # 128 + SIGINT: finished its file and stopped
        world = system.keys.world
    view = view_of_recording(recording, world)
    retries = {rid: rv.state.retries for rid, rv in view.robots.items() if rv.state is not None}
    assert set(retries) == {0, 1, 2}
    assert sum(retries.values()) > 0
    text = rendered_text(screen(view, width=160), 160)
    header = next([c.strip() for c in line.split("┃")[1:-1]] for line in text.splitlines() if "┃ retries" in line)
    rows = [[c.strip() for c in line.split("│")[1:-1]] for line in text.splitlines() if "│" in line]
    robot_rows = {r[0]: r for r in rows if len(r) == len(header) and r[0] in ("0", "1", "2")}
    for rid, n in retries.items():
        assert robot_rows[str(rid)][header.index("retries")] == str(n)


def test_a_robot_killed_mid_run_leaves_its_last_checkpoint_whole(local_system, tmp_path):
    """--checkpoint-every 1 with --save: the tables are written after every round (atomically),
    so a robot killed with SIGKILL in a later round leaves a whole file of the rounds it finished."""
    from learning.learners import LearnerConfig
    from learning.learners.persistence import load_robot_arrays, read_metadata

    save = tmp_path / "robot{id}.npz"
    with local_system(3, learner="independent", rounds=50, seed=4, max_steps=40,
                      robot_args=["--save", str(save), "--checkpoint-every", "1"]) as system:
        path = tmp_path / "robot0.npz"
        assert wait_until(lambda: path.exists() and read_metadata(path)["rounds_trained"] >= 2, 120)
        system.robot_procs[0].send_signal(signal.SIGKILL)
        system.robot_procs[0].wait(10)
    meta = read_metadata(path)
    assert meta["robot"] == 0 and meta["rounds_trained"] >= 2
    q = load_robot_arrays(path, LearnerConfig(**meta["config"]), 0)["q"]
    assert q.any()  # it holds what the robot learned
