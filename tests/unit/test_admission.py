"""Admission of requests (issue #18, `transport.admission`): every request is answered or
refused at once, lanes are served in turn, and what may wait is bounded. The env server of
§6.3 answers many robots' calls; one caller must not hold up the rest."""

from __future__ import annotations

import threading

import pytest

from transport.admission import Admission
from transport.executor import Executor
from waiting import wait_until


@pytest.fixture
def executor():
    """The server's executor, spinning on a thread as a service's does."""
    ex = Executor("test-admission")
    ex.spin_in_thread()
    yield ex
    ex.close()


class Gate:
    """A handler that blocks until released, so that the tests choose what waits."""

    def __init__(self) -> None:
        self.entered = threading.Event()
        self.release = threading.Event()

    def __call__(self) -> None:
        self.entered.set()
        self.release.wait(10)


def test_a_full_lane_refuses_at_once_naming_how_many_wait(executor):
    """A request beyond the lane's depth is refused on the caller's thread with the depth, never queued."""
    adm = Admission(executor, lane_depth=2)
    gate, refusals, served = Gate(), [], []
    adm.submit("k", 0, gate, refusals.append)
    assert gate.entered.wait(5)  # the worker holds the first; two more may wait
    for i in range(2):
        adm.submit("k", 0, lambda i=i: served.append(i), refusals.append)
    adm.submit("k", 0, lambda: served.append("late"), refusals.append)
    assert refusals == ["2 requests already wait on this key (at most 2)"]
    gate.release.set()
    assert wait_until(lambda: served == [0, 1], 5)
    adm.close()


def test_lanes_are_served_in_turn_so_a_flooded_key_delays_another_by_one_request(executor):
    """With 5 requests waiting on one key, a request on another key is served second, not sixth."""
    adm = Admission(executor, lane_depth=16)
    gate, order = Gate(), []
    adm.submit("flood", 0, gate, lambda r: None)
    assert gate.entered.wait(5)
    for i in range(5):
        adm.submit("flood", 0, lambda i=i: order.append(f"flood{i}"), lambda r: None)
    adm.submit("polite", 0, lambda: order.append("polite"), lambda r: None)
    gate.release.set()
    assert wait_until(lambda: len(order) == 6, 5)
    assert order.index("polite") == 1
    adm.close()


def test_a_request_that_waited_past_max_wait_is_refused_not_served_late(executor):
    """Served late is worse than refused: the caller has likely given up; it is told instead."""
    now = [0.0]
    adm = Admission(executor, lane_depth=4, max_wait=0.05, clock=lambda: now[0])
    gate, served, refusals = Gate(), [], []
    adm.submit("k", 0, gate, refusals.append)
    assert gate.entered.wait(5)
    adm.submit("k", 0, lambda: served.append(1), refusals.append)
    now[0] = 0.06  # it has waited past its deadline behind the held request
    gate.release.set()
    assert wait_until(lambda: len(refusals) == 1, 5)
    assert served == [] and refusals[0].startswith("waited over 0.05 s")
    assert adm.stats.refused_late == 1
    adm.close()


def test_the_byte_budget_refuses_large_requests_once_it_is_spent(executor):
    """Memory held by waiting requests is bounded by max_bytes, whatever the lanes' depths."""
    adm = Admission(executor, lane_depth=64, max_bytes=1000)
    gate, refusals = Gate(), []
    adm.submit("k", 0, gate, refusals.append)
    assert gate.entered.wait(5)
    adm.submit("a", 600, lambda: None, refusals.append)
    adm.submit("b", 600, lambda: None, refusals.append)
    assert len(refusals) == 1 and "600 bytes of requests already wait (at most 1000)" in refusals[0]
    gate.release.set()
    adm.close()


def test_closing_refuses_what_still_waits(executor):
    """A stopping server answers its waiting callers (refused) instead of leaving them to time out."""
    adm = Admission(executor, lane_depth=8)
    gate, refusals = Gate(), []
    adm.submit("k", 0, gate, refusals.append)
    assert gate.entered.wait(5)
    for _ in range(3):
        adm.submit("k", 0, lambda: None, refusals.append)
    threading.Timer(0.2, gate.release.set).start()
    adm.close()
    assert refusals == ["the server is stopping"] * 3
