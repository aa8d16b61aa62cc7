"""One flow of control per process (docs/architecture.md §6, after rclpy's single-threaded
executor): work posted from any thread runs on the thread that spins, one piece at a time, in
order, with the timers between; a wait spins and so keeps serving."""

from __future__ import annotations

import threading
import time

from transport.executor import Executor
from waiting import wait_until


def test_posted_work_runs_in_order_on_the_spinning_thread_alone():
    """§6: handlers run one at a time on the owner, whatever thread posted them."""
    ex, seen = Executor("t"), []

    def record(i: int) -> None:  # the thread it runs on, read where it runs (not where it was posted)
        seen.append((i, threading.get_ident()))

    posters = [threading.Thread(target=lambda i=i: ex.post(record, i)) for i in range(4)]
    for p in posters:
        p.start()
    for p in posters:
        p.join()
    spinner = ex.spin_in_thread()
    assert wait_until(lambda: len(seen) == 4, 5)
    ex.close()
    assert {tid for _, tid in seen} == {spinner.ident}
    assert sorted(i for i, _ in seen) == [0, 1, 2, 3]


def test_a_wait_spins_so_calls_are_answered_while_it_lasts():
    """A robot asleep in becomeWaiting still answers getPose: the wait runs what is posted."""
    ex, answered = Executor("t"), []
    ex.post(answered.append, "get_pose")
    assert not ex.spin_until(lambda: False, 0.05)  # the wait timed out …
    assert answered == ["get_pose"]  # … and served the call meanwhile


def test_spin_until_returns_as_soon_as_its_condition_holds():
    ex, box = Executor("t"), []
    threading.Timer(0.05, lambda: ex.post(box.append, 1)).start()
    t0 = time.monotonic()
    assert ex.spin_until(lambda: bool(box), 5)
    assert time.monotonic() - t0 < 2


def test_timers_fire_on_the_spinning_thread_and_can_be_cancelled():
    ex, ticks, once = Executor("t"), [], []
    timer = ex.every(0.01, lambda: ticks.append(threading.get_ident()))
    ex.after(0.02, lambda: once.append(1))
    ex.spin_until(lambda: len(ticks) >= 3 and once, 5)
    timer.cancel()
    count = len(ticks)
    ex.spin_until(lambda: False, 0.05)
    assert len(ticks) == count and once == [1] and set(ticks) == {threading.get_ident()}


def test_call_from_another_thread_returns_the_result_from_the_owner():
    ex = Executor("t")
    ex.spin_in_thread()
    owner = ex.call(threading.get_ident)
    ex.close()
    assert owner != threading.get_ident()


def test_a_failing_handler_is_logged_and_the_executor_goes_on(caplog):
    ex, after = Executor("t"), []
    ex.post(lambda: 1 / 0)
    ex.post(after.append, "next")
    ex.spin_until(lambda: bool(after), 1)
    assert after == ["next"] and "a handler failed" in caplog.text


def test_stop_ends_spin_from_another_thread():
    ex = Executor("t")
    threading.Timer(0.05, ex.stop).start()
    t0 = time.monotonic()
    ex.spin()
    assert time.monotonic() - t0 < 2 and ex.stopped
