"""The fault-injecting transport (issue #9 item 2; thesis §1.2: the channel as a white-noise
disturbance): it loses, duplicates and reorders the asked fraction, reproducibly from its
seed, and a bad fault spec is refused with a message that names the field."""

from __future__ import annotations

import pytest

from transport.faults import FaultSpec, FaultyTransport
from protocol.interfaces import ENV_INTERFACE
from protocol.models import Empty, ErrorKind
from transport.rpc import CallTimeout, EnvClient, ServiceError, Unreachable, serve_interface
from transport.base import TIMED_OUT, Reply
from transport.inprocess import InProcessTransport


def _published(spec: FaultSpec, seed: int, n: int = 2000) -> list[bytes]:
    inner = InProcessTransport()
    got: list[bytes] = []
    inner.subscribe("k", lambda _k, p: got.append(p))
    faulty = FaultyTransport(inner, spec, seed)
    for i in range(n):
        faulty.publish("k", i.to_bytes(2, "big"))
    faulty.close()  # sends what is still held back
    return got


def test_a_fifth_of_publications_is_lost_at_twenty_percent():
    got = _published(FaultSpec(drop=0.2), seed=1)
    assert 1520 <= len(got) <= 1680  # 2000·0.8 ± 4σ (σ ≈ 18)


def test_the_same_seed_gives_the_same_faults_and_another_seed_others():
    spec = FaultSpec(drop=0.1, duplicate=0.1, reorder=0.1)
    assert _published(spec, 5) == _published(spec, 5)
    assert _published(spec, 5) != _published(spec, 6)


def test_duplicates_and_reordering_keep_every_message_that_was_not_lost():
    got = _published(FaultSpec(duplicate=0.1, reorder=0.1), seed=2)
    assert set(got) == {i.to_bytes(2, "big") for i in range(2000)}
    assert len(got) > 2000  # some came twice
    assert got != sorted(got)  # some came late


def test_a_lost_reply_means_the_far_end_acted_and_the_caller_heard_nothing():
    inner = InProcessTransport()
    calls: list[bytes] = []
    inner.serve("rpc", lambda _key, p: (calls.append(p), Reply(True, p))[1])
    faulty = FaultyTransport(inner, FaultSpec(drop=1.0), seed=0)
    assert faulty.request("rpc", b"x", timeout=0.01) is None
    assert calls == []  # at drop=1 the request itself is lost first
    half = FaultyTransport(inner, FaultSpec(drop=0.5), seed=3)
    results = [half.request("rpc", b"y", timeout=0.0) for _ in range(200)]
    lost_requests, lost_replies = half.counts.by_kind["request"], half.counts.by_kind["reply"]
    assert lost_replies > 0
    assert len(calls) == 200 - lost_requests  # every request not lost reached the far end
    assert results.count(None) == lost_requests  # not delivered
    assert results.count(TIMED_OUT) == lost_replies  # delivered, answer lost: a timeout, as Zenoh reports it


class _Waker:
    """An env whose awake_all_robots counts its calls: a method that is not safe to repeat."""

    def __init__(self) -> None:
        self.woken = 0

    def __getattr__(self, name: str):
        def refuse(req: Empty) -> Empty:
            raise ServiceError(ErrorKind.BAD_REQUEST, name)
        return refuse

    def awake_all_robots(self, req: Empty) -> Empty:
        self.woken += 1
        return req


def test_a_lost_reply_to_a_call_that_is_not_idempotent_is_a_timeout_and_is_not_repeated():
    """awakeAllRobots (Appendix) over a link that loses half of what it sends: when a reply is
    lost the far end has acted once, and the caller gets a CallTimeout (not "unreachable") and
    does not call again; a lost request is retried, since it never arrived."""
    inner, env = InProcessTransport(), _Waker()
    serve_interface(inner, ENV_INTERFACE, env, lambda m: f"env/{m}")
    faulty = FaultyTransport(inner, FaultSpec(drop=0.5), seed=4)
    client = EnvClient(faulty, lambda m: f"env/{m}", timeout=0.001, retries=3, backoff=0.0)
    timeouts = 0
    for _ in range(60):
        before = env.woken
        try:
            client.awake_all_robots()
        except CallTimeout:
            timeouts += 1
            assert env.woken == before + 1  # it acted once and was not asked again
        except Unreachable:
            assert env.woken == before  # every attempt was lost on the way
    assert timeouts > 0 and faulty.counts.by_kind["reply"] == timeouts


def test_in_process_liveliness_reports_tokens_alive_now_and_every_change():
    """§6.3 presence (liveliness tokens, docs/architecture.md §5) on the in-process transport as on Zenoh: a
    watch sees the tokens already declared, then each one that comes or goes."""
    transport = InProcessTransport()
    first = transport.declare_token("w/alive/robot/0")
    changes: list[tuple[str, bool]] = []
    watch = transport.watch("w/alive/robot/*", lambda k, a: changes.append((k, a)))
    second = transport.declare_token("w/alive/robot/1")
    transport.declare_token("w/alive/env")  # outside the watched expression
    first.close()
    assert changes == [("w/alive/robot/0", True), ("w/alive/robot/1", True), ("w/alive/robot/0", False)]
    assert watch.alive() == {"w/alive/robot/1"}
    second.close()
    assert watch.wait_for(lambda alive: not alive, timeout=1.0)
    watch.close()


@pytest.mark.parametrize("text, field", [("drop=1.5", "drop"), ("lose=0.1", "lose=0.1"), ("delay=x", "delay"),
                                         ("drop", "drop"), ("delay_ms=-1", "delay_ms")])
def test_a_bad_fault_spec_is_refused_naming_what_was_wrong(text, field):
    with pytest.raises(ValueError, match=field):
        FaultSpec.parse(text)
