"""Bad input, property-based (issue #9 item 4): random and adversarial payloads at every RPC
endpoint of the env and of a robot, and at every decoder. Each gets an error reply (or a
DecodeError) that says what is wrong; the service keeps serving and its state is unchanged."""

from __future__ import annotations

import math

import msgpack
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from world.config import WorldConfig
from env_service.service import EnvService
from world.kinematic import World
from protocol.codec import DecodeError, decode, decode_any, encode, schemas
from protocol.interfaces import ENV_INTERFACE
from protocol.keys import Keys
from protocol.models import ActionList, ErrorReply, RobotData, RoundState
from transport.rpc import EnvClient, serve_interface
from transport.inprocess import InProcessTransport

KEYS = Keys("prop")
SCHEMAS = sorted(schemas())

scalars = st.one_of(st.none(), st.booleans(), st.integers(min_value=-2**63, max_value=2**64 - 1),
                    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=40), st.binary(max_size=40))
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=6),
                                                      st.dictionaries(st.text(max_size=10), inner, max_size=6)),
                      max_leaves=30)
envelopes = st.fixed_dictionaries({"schema": st.one_of(st.sampled_from(SCHEMAS), st.text(max_size=20)),
                                   "v": st.one_of(st.integers(-3, 5), st.text(max_size=3)),
                                   "data": values})
payloads = st.one_of(st.binary(max_size=300), envelopes.map(lambda e: msgpack.packb(e, use_bin_type=True)),
                     values.map(lambda v: msgpack.packb(v, use_bin_type=True)))


def _env() -> tuple[EnvService, InProcessTransport]:
    transport = InProcessTransport()
    service = EnvService(World(WorldConfig()), seed=1)
    serve_interface(transport, ENV_INTERFACE, service, KEYS.env_rpc)
    client = EnvClient(transport, KEYS.env_rpc)
    for i in range(3):
        client.add_robot(RobotData(robot_id=i, url=f"r{i}"))
    return service, transport


SERVICE, TRANSPORT = _env()


def _robot():  # type: ignore[no-untyped-def]
    from protocol.interfaces import ROBOT_INTERFACE
    from robot_agent.agent import RobotAgent, RobotServer
    from learning.learners import LearnerConfig, make_learner

    agent = RobotAgent(1, make_learner(LearnerConfig(kind="sqkf"), 1, 7), TRANSPORT, KEYS, 3)
    serve_interface(TRANSPORT, ROBOT_INTERFACE, RobotServer(agent), lambda m: KEYS.robot_rpc(1, m))
    return agent, ROBOT_INTERFACE


ROBOT, ROBOT_INTERFACE = _robot()


def snapshot(service: EnvService) -> tuple:
    w = service.world
    return (tuple(sorted(service.robots)), tuple(sorted(service.status.items())), tuple(sorted(service.actions.items())),
            tuple(sorted(service.ready)), service.step_index, tuple(w.pose), tuple(w.goal), service.global_reward)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(method=st.sampled_from([m.name for m in ENV_INTERFACE.methods]), payload=payloads)
def test_every_env_endpoint_answers_garbage_with_an_error_and_changes_nothing(method, payload):
    before = snapshot(SERVICE)
    reply = TRANSPORT.request(KEYS.env_rpc(method), payload, 1.0)
    assert reply is not None
    meth = ENV_INTERFACE.method(method)
    try:
        decode(payload, meth.request)
        valid = True
    except DecodeError:
        valid = False
    if not valid:
        assert not reply.ok
        err = decode(reply.payload, ErrorReply)
        assert err.kind == "bad_request" and err.message and err.method == method
        assert snapshot(SERVICE) == before
    # the service is still there, and answers a good request
    assert isinstance(EnvClient(TRANSPORT, KEYS.env_rpc).get_round_state(), RoundState)


@settings(max_examples=400, deadline=None)
@given(payload=payloads)
def test_every_decoder_refuses_garbage_with_a_decode_error(payload):
    try:
        message = decode_any(payload)
    except DecodeError as exc:
        assert str(exc)  # it says what is wrong
        return
    assert decode(encode(message), type(message)) == message  # what passes is a real, re-encodable message


@settings(max_examples=100, deadline=None)
@given(x=st.floats(allow_nan=True, allow_infinity=True), y=st.floats(allow_nan=True, allow_infinity=True))
def test_non_finite_poses_never_get_in(x, y):
    payload = msgpack.packb({"schema": "SetBoxPose", "v": 1, "data": {"pose": {"x": x, "y": y, "theta": 0.0}}})
    reply = TRANSPORT.request(KEYS.env_rpc("set_box_pose"), payload, 1.0)
    if not (math.isfinite(x) and math.isfinite(y)):
        assert reply is not None and not reply.ok and "finite" in decode(reply.payload, ErrorReply).message


def test_an_oversized_list_is_refused():
    huge = msgpack.packb({"schema": "ActionList", "v": ActionList.schema_version,
                          "data": {"actions": list(range(10_000)), "is_initial_action": True}})
    try:
        decode(huge, schemas()["ActionList"])
    except DecodeError as exc:
        assert "actions" in str(exc)
    else:
        raise AssertionError("an ActionList of 10,000 actions was accepted")


@settings(max_examples=200)
@given(method=st.sampled_from([m.name for m in ROBOT_INTERFACE.methods]), payload=payloads)
def test_every_robot_endpoint_answers_garbage_with_an_error_and_takes_nothing_in(method, payload):
    meth = ROBOT_INTERFACE.method(method)
    try:
        decode(payload, meth.request)
        return  # a valid request is not what this test is about
    except DecodeError:
        pass
    reply = TRANSPORT.request(KEYS.robot_rpc(1, method), payload, 1.0)
    assert reply is not None and not reply.ok
    assert decode(reply.payload, ErrorReply).kind == "bad_request"
    assert ROBOT._inbox.empty() and not ROBOT.am_sleeping()  # nothing reached the robot thread


def test_an_oversized_message_is_refused_at_every_env_endpoint_before_parsing():
    """A 2 MiB request (a valid envelope round a huge string, and raw bytes): refused with
    the size in the message, at every endpoint, with the env's state unchanged."""
    big_envelope = msgpack.packb({"schema": "RobotId", "v": 1, "data": {"robot_id": 0, "pad": "x" * (2 << 20)}})
    for payload in (big_envelope, b"\x00" * (2 << 20)):
        for meth in ENV_INTERFACE.methods:
            before = snapshot(SERVICE)
            reply = TRANSPORT.request(KEYS.env_rpc(meth.name), payload, 1.0)
            assert reply is not None and not reply.ok
            err = decode(reply.payload, ErrorReply)
            assert err.kind == "bad_request" and "byte limit" in err.message
            assert snapshot(SERVICE) == before


@settings(max_examples=100, deadline=None)
@given(version=st.integers(min_value=-2**31, max_value=2**31).filter(lambda v: v != 1))
def test_an_unknown_schema_version_is_refused_naming_the_version(version):
    payload = msgpack.packb({"schema": "RobotId", "v": version, "data": {"robot_id": 0}})
    reply = TRANSPORT.request(KEYS.env_rpc("set_robot_ready"), payload, 1.0)
    assert reply is not None and not reply.ok
    assert f"version {version}" in decode(reply.payload, ErrorReply).message
