"""A TLS-only env with access control (issue #9 item 5; thesis §6.3's distributed design
deployed on a LAN): certificates from deploy/tls/make-certs.sh (openssl), configs from
`sqkf security config`, real processes. A client without a certificate cannot connect,
robots with their own certificates play a round, and a robot that tries to answer,
publish or call the env as another id, or to place the box, is refused."""

from __future__ import annotations

import subprocess
import sys
import threading
from pathlib import Path

import pytest
import zenoh

from protocol.codec import decode, encode
from protocol.keys import Keys
from protocol.models import (EMPTY, ActionList, ErrorReply, Pose, PoseReply, RobotState, SetBoxPose, SetRobotPose,
                             StepReport)
from protocol.models import SetRobotStatus as RobotStatusChange
from transport.base import Reply
from transport.zenoh_session import ZenohTransport, make_config
from waiting import wait_until
from repo_paths import REPO

WORLD = "tlsworld"


def _sqkf(*args: str) -> None:
    subprocess.run([sys.executable, "-m", "sqkf", *args], check=True, capture_output=True)


@pytest.fixture(scope="module")
def certs(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("pki")
    names = ["env", "robot-0", "robot-1", "robot-2", "monitor"]
    subprocess.run(["bash", str(REPO / "deploy" / "tls" / "make-certs.sh"), str(out / "certs"), *names], check=True,
                   capture_output=True)
    c = str(out / "certs")
    _sqkf("security", "config", "env", "--certs", c, "--robots", "3", "--world", WORLD, "--out", str(out / "env.json5"))
    for i in range(3):
        _sqkf("security", "config", "robot", "--id", str(i), "--certs", c, "--out", str(out / f"robot-{i}.json5"))
    _sqkf("security", "config", "observer", "--name", "monitor", "--certs", c, "--out", str(out / "monitor.json5"))
    return out


def _open_with(config: Path, endpoint: str) -> ZenohTransport:
    return ZenohTransport.open("client", connect=[endpoint], config_file=str(config))


def test_a_tls_only_env_admits_certified_robots_and_refuses_everyone_else(local_system, certs: Path):
    with local_system(3, learner="independent", rounds=1, seed=3, max_steps=30, world=WORLD, listen="tls/127.0.0.1:0",
                      env_args=["--zenoh-config", str(certs / "env.json5")],
                      robot_extra={i: ["--zenoh-config", str(certs / f"robot-{i}.json5")] for i in range(3)},
                      session_config=certs / "monitor.json5") as system:
        endpoint = system.endpoint
        assert endpoint.startswith("tls/")
        # robots with their own certificates play the round through the TLS-only env
        assert system.wait_robots(120) == [0, 0, 0]
        assert len(system.events("RoundEvent")) == 1

        # no certificate: no session (plain TCP to the TLS port, and TLS without a client certificate)
        port = endpoint.rsplit(":", 1)[1]
        for ep in (f"tcp/127.0.0.1:{port}", endpoint):
            cfg = make_config("client", connect=[ep])
            cfg.insert_json5("connect/timeout_ms", "1500")
            if ep.startswith("tls/"):
                cfg.insert_json5("transport/link/tls/root_ca_certificate", f'"{certs / "certs" / "ca.pem"}"')
            with pytest.raises(zenoh.ZError, match="connect"):
                zenoh.open(cfg).close()

        # robot 1's certificate, answering and publishing as robot 2: refused; as itself: admitted
        keys = Keys(WORLD)
        impostor = _open_with(certs / "robot-1.json5", endpoint)
        try:
            for rid in (1, 2):
                answer = Reply(True, encode(PoseReply(pose=Pose(x=float(rid), y=0.0))))
                impostor.serve(keys.robot_rpc(rid, "get_pose"), lambda _key, _p, a=answer: a)
            seen = {1: threading.Event(), 2: threading.Event()}
            own_states = [0]

            def on_state(_k: str, p: bytes) -> None:
                rid = decode(p, RobotState).robot_id
                seen[rid].set()
                own_states[0] += rid == 1
            system.transport.subscribe(keys.robot_state(), on_state)

            def own_answer() -> bool:
                got = system.transport.request(keys.robot_rpc(1, "get_pose"), encode(EMPTY), 1.0)
                return got is not None and decode(got.payload, PoseReply).pose.x == 1.0

            def states_sent_and_own_seen() -> bool:
                for rid in (2, 1):
                    impostor.publish(keys.robot_state(rid), encode(RobotState(robot_id=rid, alive=True, sleeping=False,
                                                                               pose=Pose(x=0.0, y=0.0))))
                return own_states[0] >= 3  # every one gets through, not only the first (it sees our subscription)
            assert wait_until(own_answer, 10)
            assert system.transport.request(keys.robot_rpc(2, "get_pose"), encode(EMPTY), 1.0) is None
            assert wait_until(states_sent_and_own_seen, 10)
            assert not seen[2].is_set()
            # the one-way step report (issue #17): its own key only, and the action list to any peer
            reports: set[str] = set()
            system.transport.subscribe(keys.step_report("*"), lambda k, _p: reports.add(k.rsplit("/", 1)[1]))
            lists: set[int] = set()
            system.transport.subscribe(keys.root + "/robot/*/actions", lambda k, _p: lists.add(int(k.split("/")[-2])))

            def reports_sent_and_own_seen() -> bool:
                for rid in (2, 1):
                    impostor.publish(keys.step_report(rid), encode(StepReport(robot_id=rid, action=0, round=0,
                                                                              step=0)))
                impostor.publish(keys.action_list(2), encode(ActionList(actions=(0, 1), is_initial_action=False)))
                return "1" in reports and 2 in lists
            assert wait_until(reports_sent_and_own_seen, 10)
            assert "2" not in reports
            # only the env places the box: robot 1 may read the env, but not call set_box_pose
            assert impostor.request(keys.env_rpc("get_box_pose"), encode(EMPTY), 2.0) is not None
            assert impostor.request(keys.env_rpc("set_box_pose"), encode(SetBoxPose(pose=Pose(x=100.0, y=100.0))),
                                    1.0) is None
            # nor act for robot 2: not on robot 2's key, not on the shared key, and on its own key the
            # env refuses another robot's id
            as_2 = encode(RobotStatusChange(robot_id=2, status=False))
            assert impostor.request(keys.env_robot_rpc("set_robot_status", 2), as_2, 1.0) is None
            assert impostor.request(keys.env_rpc("set_robot_status"), as_2, 1.0) is None
            refused = impostor.request(keys.env_robot_rpc("set_robot_status", 1), as_2, 2.0)
            assert refused is not None and not refused.ok
            assert decode(refused.payload, ErrorReply).kind == "bad_request"
            own = impostor.request(keys.env_robot_rpc("set_robot_pose", 1),
                                   encode(SetRobotPose(robot_id=1, pose=Pose(x=5.0, y=5.0))), 2.0)
            assert own is not None and own.ok
        finally:
            impostor.close()
