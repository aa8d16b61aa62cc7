"""The env and every robot as separate OS processes over Zenoh on loopback (issue #3
items 3, 5-7): liveliness-based start-up, clean teardown, no fixed ports, and with the
same seed the same actions, box trajectory and rewards as the in-process path."""

from __future__ import annotations

import msgpack
import numpy as np
import pytest

from world.config import WorldConfig
from sqkf.harness import LocalSystem
from world.kinematic import World
from protocol.codec import decode
from protocol.models import ErrorReply, RobotData, RobotId
from transport.rpc import RemoteError
from learning.learners import LearnerConfig, make_team
from learning.training.stepwise import run_round_stepwise
from waiting import wait_until
from repo_paths import DEPLOY


def expected_rounds(kind: str, seed: int, rounds: int, max_steps: int):
    cfg = WorldConfig(max_steps=max_steps)
    world = World(cfg)
    world.seed_rounds(seed)
    learners = make_team(LearnerConfig(kind=kind), seed=seed)
    return [run_round_stepwise(world, learners) for _ in range(rounds)]


@pytest.mark.parametrize("kind, robot_args", [("sqkf", []), ("team", []),
                                              ("sqkf", ["--mode", "peer", "--listen", "tcp/127.0.0.1:0"]),
                                              ("sqkf", ["--step-messages", "rpc"])],
                         ids=["sqkf", "team", "sqkf-peer-links", "sqkf-rpc-wire"])
def test_separate_processes_reproduce_the_in_process_rounds(kind, robot_args):
    """Same seed → identical actions, box poses and rewards, robots as real subprocesses;
    whether the robots link to each other directly or only through the env, and whether the
    step's messages go one-way or as the thesis's calls (§6.3)."""
    with LocalSystem(3, learner=kind, rounds=2, seed=5, max_steps=80, robot_args=robot_args) as system:
        assert system.wait_robots(120) == [0, 0, 0]
        steps = system.events("StepEvent")
        rounds = system.events("RoundEvent")
    assert len(rounds) == 2
    expected = expected_rounds(kind, 5, 2, 80)
    np.testing.assert_array_equal([s["actions"] for s in steps], np.concatenate([e[0] for e in expected]))
    np.testing.assert_array_equal([s["reward"] for s in steps], np.concatenate([e[1] for e in expected]))
    np.testing.assert_array_equal([[s["box"]["x"], s["box"]["y"], s["box"]["theta"]] for s in steps],
                                  np.concatenate([e[2][1:] for e in expected]))


def test_a_paced_env_spaces_its_steps_and_plays_the_same_rounds():
    """`sqkf env --pace 40`: at most 40 team steps a second, so n steps take at least (n − 1) × 25 ms
    (a lower bound, which load cannot break; the log's times of single events jitter by the
    writing); the pace changes when the team acts, not what it does: the same seed gives the
    in-process rounds (§6.3's protocol)."""
    with LocalSystem(3, learner="sqkf", rounds=1, seed=5, max_steps=60, pace=40) as system:
        assert system.wait_robots(120) == [0, 0, 0]
        rows = system.event_rows("StepEvent")
    took = rows[-1]["t"] - rows[0]["t"]
    assert len(rows) >= 2 and took >= 0.95 * (len(rows) - 1) / 40, f"{len(rows)} steps in {took:.2f} s"
    (actions, rewards, _), = expected_rounds("sqkf", 5, 1, 60)
    np.testing.assert_array_equal([r["data"]["actions"] for r in rows], actions)
    np.testing.assert_array_equal([r["data"]["reward"] for r in rows], rewards)


def test_bad_requests_from_another_process_are_refused_and_the_env_keeps_serving():
    """Unknown robot id, an action outside the table, a duplicate registration: error replies
    that say what was wrong, no state change, and the env still answers. The team is held
    unassembled (robot 2 starts last) so that robot 0 is surely registered at the duplicate."""
    with LocalSystem(3, learner="sqkf", rounds=1, seed=2, max_steps=40, start_robots=False) as system:
        system.start_robot_processes(2)
        env = system.env_client()
        assert wait_until(lambda: len(env.get_robot_url_list().urls) == 2, 60)
        with pytest.raises(RemoteError, match="unknown_robot"):
            env.set_robot_ready(RobotId(robot_id=7))
        action_9 = msgpack.packb({"schema": "SetRobotAction", "v": 1, "data": {"robot_id": 0, "action": 9}})
        reply = system.transport.request(system.keys.env_rpc("set_robot_action"), action_9, 2.0)
        assert reply is not None and not reply.ok
        assert "action" in decode(reply.payload, ErrorReply).message
        with pytest.raises(RemoteError, match="duplicate"):
            env.add_robot(RobotData(robot_id=0, url="impostor"))
        assert "impostor" not in env.get_robot_url_list().urls
        system.start_robot_processes()
        assert system.wait_robots(60) == [0, 0, 0]
        assert len(system.events("RoundEvent")) == 1


def test_router_setup_runs_a_round_with_the_env_as_a_client(local_system):
    """deploy/: the router set-up — a standalone `sqkf router`, the env and robots its clients
    (started through the `local_system` fixture)."""
    with local_system(3, learner="independent", rounds=1, seed=4, max_steps=30, standalone_router=True) as system:
        assert system.wait_robots(90) == [0, 0, 0]
        assert len(system.events("RoundEvent")) == 1


def test_deploy_configs_are_valid_zenoh_configs():

    from transport.zenoh_session import make_config

    configs = sorted(DEPLOY.glob("*.json5"))
    assert len(configs) == 3
    for path in configs:
        make_config(config_file=str(path))


def test_env_marks_a_dead_robot_not_alive(local_system):
    """Presence: when a robot's liveliness token goes away the env sets its status false."""
    import signal

    with local_system(3, learner="independent", rounds=1000, seed=1, max_steps=5000, pace=100) as system:
        env = system.env_client()
        assert wait_until(lambda: len(env.get_robot_status_list().statuses) == 3, 20)
        system.robot_procs[2].send_signal(signal.SIGKILL)
        system.robot_procs[2].wait(10)

        def robot2_down() -> bool:
            return {s.robot_id: s.alive for s in env.get_robot_status_list().statuses}[2] is False
        assert wait_until(robot2_down, 15)


def test_robots_that_lose_the_env_past_the_link_grace_write_their_tables_and_exit_3(local_system, tmp_path):
    """Issue #31: a robot that loses the env (its token goes, and nothing answers) keeps its
    tables and waits --link-grace seconds for it; then it writes its --save tables and exits
    with code 3 and one line naming the grace, instead of waiting forever."""
    import signal

    from learning.learners.persistence import read_metadata

    save = tmp_path / "robot{id}.npz"
    with local_system(3, learner="independent", rounds=1000, seed=1, max_steps=5000, pace=100, logs=True,
                      robot_args=["--link-grace", "2", "--save", str(save)]) as system:
        assert wait_until(lambda: len(system.events("StepEvent")) > 5, 30)
        system.env_proc.send_signal(signal.SIGKILL)
        codes = system.wait_robots(30)
        said = [system.robot_output(i).read_text() for i in range(3)]
    assert codes == [3, 3, 3]
    for i in range(3):
        assert f"robot {i}: the env did not answer for 2 s (--link-grace 2)" in said[i]
        assert said[i].count("lost the env") == 1 and "Traceback" not in said[i]
        assert read_metadata(tmp_path / f"robot{i}.npz")["robot"] == i


def test_robot_processes_load_trained_tables_and_save_their_own(local_system, tmp_path):
    """§6.4: robots start from tables exported by `sqkf train` and write back what they learned."""
    from sqkf.cli import main
    from learning.learners.persistence import load_robot_arrays, read_metadata

    trained = tmp_path / "trained.npz"
    assert main(["train", "--learner", "independent", "--rounds", "3", "--max-steps", "200", "--out", str(trained)]) == 0
    save = str(tmp_path / "robot{id}.npz")
    with local_system(3, learner="independent", rounds=1, seed=0, max_steps=50, tables=trained,
                      robot_args=["--save", save]) as system:
        assert system.wait_robots(90) == [0, 0, 0]
    config = LearnerConfig(**read_metadata(trained)["config"])
    for i in range(3):
        path = tmp_path / f"robot{i}.npz"
        meta = read_metadata(path)
        assert meta["robot"] == i and meta["rounds_trained"] == 1
        mine = load_robot_arrays(path, config, i)["q"]
        start = load_robot_arrays(trained, config, i)["q"]
        assert mine.shape == start.shape and not np.array_equal(mine, start)  # it kept learning


def test_wrong_phase_and_wrong_schema_version_from_another_process_change_nothing(local_system):
    """Bad input to the env process: readiness without an action (wrong phase), a payload of
    an unsupported schema version: clear error replies, no state change, still serving."""
    with local_system(3, start_robots=False, seed=9) as system:
        env = system.env_client()
        env.add_robot(RobotData(robot_id=0, url="sqkf/test/robot/0"))
        with pytest.raises(RemoteError, match="without an action"):
            env.set_robot_ready(RobotId(robot_id=0))
        assert env.get_round_state().ready == ()
        v9 = msgpack.packb({"schema": "RobotId", "v": 9, "data": {"robot_id": 0}})
        reply = system.transport.request(system.keys.env_rpc("set_robot_ready"), v9, 2.0)
        assert "version 9" in decode(reply.payload, ErrorReply).message
        assert env.get_round_state().ready == ()
        assert env.get_robot_url_list().urls == ("sqkf/test/robot/0",)
