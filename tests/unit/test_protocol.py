"""The wire contract (issue #3 item 1): models, the schema-carrying msgpack codec, key
expressions and the typed RPC layer over the in-process transport."""

from __future__ import annotations

import msgpack
import pytest

from protocol.codec import DecodeError, decode, encode, peek_schema
from protocol.interfaces import ENV_INTERFACE, ROBOT_INTERFACE
from protocol.keys import Keys
from protocol.models import ActionList, BoolReply, Empty, ErrorKind, ErrorReply, Pose, PoseReply, RobotData, TraceBatch
from transport.rpc import EnvClient, RemoteError, RobotClient, ServiceError, Unreachable, serve_interface
from transport.trace import TraceBuffer
from transport.base import key_matches
from transport.inprocess import InProcessTransport
from repo_paths import REPO


class FakeRobot:
    """A robotServerInterface implementation with visible state."""

    def __init__(self) -> None:
        self.lists: list[ActionList] = []
        self.sleeping = True

    def receive_robot_action_list(self, req: ActionList) -> Empty:
        if len(req.actions) > 2:
            raise ServiceError(ErrorKind.WRONG_PHASE, "robot 3 is last; it takes lists of at most 2 actions")
        self.lists.append(req)
        self.sleeping = False
        return Empty()

    def get_pose(self, req: Empty) -> PoseReply:
        return PoseReply(pose=Pose(x=1.0, y=2.0, theta=0.5))

    def awake_me(self, req: Empty) -> BoolReply:
        was = self.sleeping
        self.sleeping = False
        return BoolReply(value=was)

    def is_sleeping(self, req: Empty) -> BoolReply:
        return BoolReply(value=self.sleeping)


@pytest.fixture
def robot_link():
    transport = InProcessTransport()
    keys = Keys("t")
    robot = FakeRobot()
    batches: list[TraceBatch] = []
    buffer = TraceBuffer("robot/3", batches.append)

    def traces() -> list[tuple[str, bool]]:
        buffer.flush()
        return [(b.methods[c], ok) for b in batches for c, ok in zip(b.calls, b.ok)]

    serve_interface(transport, ROBOT_INTERFACE, robot, lambda m: keys.robot_rpc(3, m), trace=buffer.record)
    client = RobotClient(transport, lambda m: keys.robot_rpc(3, m), timeout=0.5, retries=1, backoff=0.0)
    return transport, keys, robot, client, traces


def test_codec_round_trips_a_message_with_its_schema():
    msg = RobotData(robot_id=2, url="sqkf/w/robot/2", force=12.5, pose=Pose(x=1, y=2, theta=0.1))
    payload = encode(msg)
    assert peek_schema(payload) == ("RobotData", 1)
    assert decode(payload, RobotData) == msg


def test_codec_refuses_another_schema():
    with pytest.raises(DecodeError, match="'Pose' where 'ActionList'"):
        decode(encode(Pose(x=0, y=0)), ActionList)


def test_codec_refuses_another_version():
    payload = msgpack.packb({"schema": "Pose", "v": 7, "data": {"x": 0, "y": 0}})
    with pytest.raises(DecodeError, match="version 7"):
        decode(payload, Pose)


@pytest.mark.parametrize("payload, match", [(b"\xc1\x00", "not msgpack"), (msgpack.packb([1, 2]), "envelope"),
                                            (msgpack.packb({"schema": "Pose", "v": 1, "data": {"x": "a", "y": 0}}),
                                             "x:")])
def test_codec_names_what_is_wrong(payload, match):
    with pytest.raises(DecodeError, match=match):
        decode(payload, Pose)


def test_non_finite_coordinates_are_refused():
    with pytest.raises(ValueError, match="finite"):
        Pose(x=float("nan"), y=0.0)


def test_action_list_refuses_repeated_and_unknown_actions():
    """§4.2.1: the list holds distinct actions of the table of Fig 3.16."""
    with pytest.raises(ValueError, match="appears twice"):
        ActionList(actions=(1, 1), is_initial_action=False)
    with pytest.raises(ValueError, match=r"actions\.0\s+Input should be less than 6"):
        ActionList(actions=(6,), is_initial_action=True)


def test_keys_follow_the_design_scheme():
    k = Keys("lab1")
    assert k.env_rpc("get_goal") == "sqkf/lab1/env/rpc/get_goal"
    assert k.robot_rpc(2, "get_pose") == "sqkf/lab1/robot/2/rpc/get_pose"
    assert k.alive("robot", 2) == "sqkf/lab1/alive/robot/2"
    assert k.env_events == "sqkf/lab1/env/events"
    with pytest.raises(ValueError, match="world"):
        Keys("a/b")


@pytest.mark.parametrize("expr, key, expected", [
    ("a/*/c", "a/b/c", True), ("a/*/c", "a/b/d/c", False), ("a/**", "a", True), ("a/**", "a/b/c", True),
    ("a/**/c", "a/c", True), ("a/**/c", "a/x/y/c", True), ("a/*", "a", False)])
def test_key_matching_follows_zenoh_wildcards(expr, key, expected):
    assert key_matches(expr, key) is expected


def test_typed_call_returns_the_reply_model(robot_link):
    """robotServerInterface.getPose → PoseReply."""
    *_, client, traces = robot_link
    reply = client.get_pose()
    assert reply == PoseReply(pose=Pose(x=1.0, y=2.0, theta=0.5))
    assert traces()[-1] == ("get_pose", True)


def test_action_list_passing_wakes_the_receiver(robot_link):
    """receiveRobotActionList(actionList, isInitialAction) hands the list over and awakens it."""
    _, _, robot, client, _ = robot_link
    client.receive_robot_action_list(ActionList(actions=(0, 3), is_initial_action=False))
    assert robot.lists[-1].actions == (0, 3) and not robot.sleeping


def test_refusal_arrives_as_remote_error_and_changes_nothing(robot_link):
    _, _, robot, client, traces = robot_link
    with pytest.raises(RemoteError) as err:
        client.receive_robot_action_list(ActionList(actions=(0, 1, 2), is_initial_action=False))
    assert err.value.kind == "wrong_phase" and "at most 2" in err.value.remote_message
    assert robot.lists == [] and robot.sleeping
    assert traces()[-1] == ("receive_robot_action_list", False)


def test_malformed_payload_gets_an_error_reply_and_the_service_keeps_serving(robot_link):
    transport, keys, _, client, _ = robot_link
    reply = transport.request(keys.robot_rpc(3, "get_pose"), b"\x00garbage", 1.0)
    assert reply is not None and not reply.ok
    err = decode(reply.payload, ErrorReply)
    assert err.kind == "bad_request" and "msgpack" in err.message
    assert client.is_sleeping() == BoolReply(value=True)


def test_wrong_request_schema_is_refused(robot_link):
    transport, keys, *_ = robot_link
    reply = transport.request(keys.robot_rpc(3, "awake_me"), encode(Pose(x=0, y=0)), 1.0)
    assert "'Pose' where 'Empty'" in decode(reply.payload, ErrorReply).message


def test_nobody_serving_raises_unreachable():
    client = EnvClient(InProcessTransport(), Keys("t").env_rpc, timeout=0.1, retries=2, backoff=0.0)
    with pytest.raises(Unreachable):
        client.get_goal()


def test_a_service_bug_is_reported_not_raised_in_the_server():
    class Broken(FakeRobot):
        def get_pose(self, req: Empty) -> PoseReply:
            raise ZeroDivisionError("boom")

    transport = InProcessTransport()
    serve_interface(transport, ROBOT_INTERFACE, Broken(), lambda m: f"r/{m}")
    client = RobotClient(transport, lambda m: f"r/{m}", backoff=0.0)
    with pytest.raises(RemoteError, match="internal: ZeroDivisionError: boom"):
        client.get_pose()
    assert client.is_sleeping().value is True


def test_wrong_request_type_fails_locally():
    client = RobotClient(InProcessTransport(), lambda m: m)
    with pytest.raises(TypeError, match="takes ActionList"):
        client.receive_robot_action_list(Empty())


def test_serving_an_incomplete_implementation_names_the_missing_method():
    with pytest.raises(TypeError, match="isSleeping"):
        class Half:
            def receive_robot_action_list(self, r): ...
            def get_pose(self, r): ...
            def awake_me(self, r): ...
        serve_interface(InProcessTransport(), ROBOT_INTERFACE, Half(), lambda m: m)


def test_interfaces_cover_every_java_method_of_the_thesis():
    """Appendix: 20 methods of envServerInterface, 4 of robotServerInterface."""
    java_env = {"addRobot", "getGoal", "getObstacleGroup", "getBoxPose", "getBoxDimension", "getRobotUrlList",
                "getRobotStatusList", "getGlobalReward", "getDetectionRadius", "getRobotPoseList", "getRobotDataList",
                "awakeAllRobots", "awakeRobot", "allRobotReady", "setRobotAction", "setRobotReady", "setBoxPose",
                "clearAllRobotReady", "setRobotPose", "setRobotStatus"}
    assert java_env <= {m.java for m in ENV_INTERFACE.methods}
    assert {m.java for m in ROBOT_INTERFACE.methods} == {"receiveRobotActionList", "getPose", "awakeMe", "isSleeping"}


@pytest.mark.parametrize("page", ["README.md", "docs/thesis.md"])
def test_the_interface_table_of_the_docs_matches_the_interfaces(page):
    """The README's and the thesis page's Java → Python → key → models table is the one the
    code defines (the thesis's Appendix interfaces)."""

    from protocol.interfaces import markdown_table

    text = (REPO / page).read_text()
    assert markdown_table() in text


def test_a_failing_periodic_publication_is_logged_once_and_the_ticks_go_on(caplog):
    """The periodic publications (docs/architecture.md §5: robot state, traces, the world snapshot) survive a
    failing one: it is reported once per run of failures, and the ticks go on."""
    import logging

    from transport.executor import Executor
    from waiting import wait_until

    calls: list[int] = []

    def flaky() -> None:
        calls.append(1)
        if len(calls) <= 3:
            raise OSError("link down")

    with caplog.at_level(logging.ERROR, logger="transport.executor"):
        executor = Executor("test-ticks")
        executor.every(0.005, flaky)
        executor.spin_in_thread()
        assert wait_until(lambda: len(calls) >= 6, 5), "the ticks stopped after a failure"
        executor.close()
    failures = [r for r in caplog.records if "periodic publication failed" in r.getMessage()]
    assert len(failures) == 1 and "link down" in failures[0].exc_text
