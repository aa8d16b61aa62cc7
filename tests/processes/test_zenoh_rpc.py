"""Typed RPC and presence across real processes over Zenoh on loopback (issue #3 items 1
and 4; thesis §6.3: a robot calls another robot's remote methods)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys

import pytest

from protocol.codec import decode, encode
from protocol.keys import Keys
from protocol.models import ActionList, BoolReply, ErrorReply, Pose
from transport.rpc import RemoteError, RobotClient, Unreachable
from transport.zenoh_session import ZenohTransport
from repo_paths import PROCS, REPO

WORLD = "zt"


@pytest.fixture
def hub():
    transport = ZenohTransport.open("router", listen=["tcp/127.0.0.1:0"], admin=True)
    try:
        yield transport, next(loc for loc in transport.router_locators() if loc.startswith("tcp/"))
    finally:
        transport.close()


@pytest.fixture
def robots(hub):
    transport, endpoint = hub
    keys = Keys(WORLD)
    watch = transport.watch(keys.alive("robot", None) + "/*")
    env = dict(os.environ, PYTHONPATH=str(REPO))
    procs = {i: subprocess.Popen([sys.executable, str(PROCS / "fake_robot.py"), endpoint, WORLD, str(i)],
                                 env=env) for i in (1, 2)}
    try:
        assert watch.wait_for(lambda alive: len(alive) == 2, timeout=20), f"robots did not come up: {watch.alive()} {[p.poll() for p in procs.values()]}"
        yield transport, keys, procs, watch
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.terminate()
        for p in procs.values():
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                p.kill()
        watch.close()


def client_for(transport, keys, robot_id, **kw):
    return RobotClient(transport, lambda m: keys.robot_rpc(robot_id, m), timeout=2.0, **kw)


def test_remote_methods_answer_across_processes(robots):
    """§6.3.1: getPose, awakeMe, isSleeping and receiveRobotActionList of another process."""
    transport, keys, *_ = robots
    r2 = client_for(transport, keys, 2)
    assert r2.is_sleeping() == BoolReply(value=True)
    r2.receive_robot_action_list(ActionList(actions=(4, 1), is_initial_action=False))
    assert r2.is_sleeping() == BoolReply(value=False)
    assert r2.get_pose().pose == Pose(x=2.0, y=2.0, theta=0.0)
    assert client_for(transport, keys, 1).awake_me() == BoolReply(value=True)


def test_refusal_from_another_process_carries_the_servers_message(robots):
    transport, keys, *_ = robots
    with pytest.raises(RemoteError) as err:
        client_for(transport, keys, 1).receive_robot_action_list(ActionList(actions=(2,), is_initial_action=True))
    assert err.value.kind == "wrong_phase" and "must be empty" in err.value.remote_message


def test_malformed_payload_from_another_process_gets_an_error_and_service_survives(robots):
    transport, keys, *_ = robots
    reply = transport.request(keys.robot_rpc(1, "get_pose"), b"\xff\x00 not msgpack", 2.0)
    assert reply is not None and not reply.ok
    assert decode(reply.payload, ErrorReply).kind == "bad_request"
    reply = transport.request(keys.robot_rpc(1, "is_sleeping"), encode(Pose(x=1, y=1)), 2.0)
    assert "'Pose' where 'Empty'" in decode(reply.payload, ErrorReply).message
    assert client_for(transport, keys, 1).is_sleeping().value is True


def test_killed_robot_disappears_from_liveliness_and_becomes_unreachable(robots):
    """Presence: a robot's token goes away when its process dies; calls then fail fast."""
    transport, keys, procs, watch = robots
    procs[2].send_signal(signal.SIGKILL)
    procs[2].wait(10)
    assert watch.wait_for(lambda alive: keys.alive("robot", 2) not in alive, timeout=15)
    with pytest.raises(Unreachable):
        client_for(transport, keys, 2, retries=1, backoff=0.01).get_pose()
    assert client_for(transport, keys, 1).is_sleeping().value is True


def test_liveliness_token_lives_as_long_as_the_transport(hub):
    """A dropped handle must not undeclare a token (zenoh drops it with its object):
    presence lasts until the transport closes, and its end is seen."""
    import gc

    transport, endpoint = hub
    watch = transport.watch("sqkf/zt/alive/**")
    client = ZenohTransport.open("client", connect=[endpoint])
    try:
        client.declare_token("sqkf/zt/alive/env")
        gc.collect()
        assert watch.wait_for(lambda alive: "sqkf/zt/alive/env" in alive, timeout=10)
    finally:
        client.close()
    assert watch.wait_for(lambda alive: "sqkf/zt/alive/env" not in alive, timeout=10)
    watch.close()


def test_a_subscriber_is_given_each_samples_own_key_on_an_exact_and_a_wildcard_key(hub):
    """A subscription names each sample's key to its listener (§6.3: the env tells robots
    apart by the key a report comes on), whether it was declared on that key exactly, where
    the key is taken from the declaration, or on a wildcard, where it is read from the sample."""
    import threading

    transport, endpoint = hub
    got: dict[str, list[tuple[str, bytes]]] = {"exact": [], "wild": []}
    both = threading.Condition()

    def listener(name):
        def on(key, payload):
            with both:
                got[name].append((key, payload))
                both.notify_all()
        return on

    subs = [transport.subscribe("sqkf/zt/keys/a", listener("exact")),
            transport.subscribe("sqkf/zt/keys/*", listener("wild"))]
    client = ZenohTransport.open("client", connect=[endpoint])
    try:
        assert client.wait_for_subscribers("sqkf/zt/keys/a", timeout=10)
        assert client.wait_for_subscribers("sqkf/zt/keys/b", timeout=10)
        client.publish("sqkf/zt/keys/a", b"to a")
        client.publish("sqkf/zt/keys/b", b"to b")
        with both:
            assert both.wait_for(lambda: len(got["exact"]) == 1 and len(got["wild"]) == 2, timeout=10), got
    finally:
        client.close()
        for s in subs:
            s.close()
    assert got["exact"] == [("sqkf/zt/keys/a", b"to a")]
    assert sorted(got["wild"]) == [("sqkf/zt/keys/a", b"to a"), ("sqkf/zt/keys/b", b"to b")]


def test_a_callback_on_zenohs_own_thread_keeps_its_python_state_from_one_message_to_the_next(hub):
    """§6.3's robots each take a message per step on Zenoh's thread: that thread's Python state
    (here a `threading.local`, which lives in it) lasts from one callback to the next, not made
    and dropped per message (transport.thread_state)."""
    import threading

    from transport.executor import Executor

    transport, endpoint = hub
    local, seen, got = threading.local(), [], threading.Condition()

    def on(_key, _payload):
        local.calls = getattr(local, "calls", 0) + 1
        with got:
            seen.append((threading.get_ident(), local.calls))
            got.notify_all()

    client = ZenohTransport.open("client", connect=[endpoint])
    try:
        client.subscribe("sqkf/zt/kept", on, Executor("kept", where_it_lands=True))  # runs on Zenoh's thread
        assert transport.wait_for_subscribers("sqkf/zt/kept", timeout=10)
        for i in range(5):
            transport.publish("sqkf/zt/kept", bytes([i]))
        with got:
            assert got.wait_for(lambda: len(seen) == 5, timeout=10), seen
    finally:
        client.close()
    assert threading.get_ident() not in {ident for ident, _ in seen}  # not this (Python) thread's
    for ident in {ident for ident, _ in seen}:
        calls = [n for i, n in seen if i == ident]
        assert calls == list(range(1, len(calls) + 1))
