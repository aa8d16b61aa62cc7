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


# -- where_it_lands: the env's executor (docs/architecture.md §6) ------------------------------
def test_work_landing_while_nobody_runs_runs_on_the_thread_it_lands_on():
    """§6: the env applies a report where it lands (a Zenoh callback's thread), with no hand-off."""
    ex, seen = Executor("t", where_it_lands=True), []
    ex.spin_in_thread()
    poster = threading.Thread(target=lambda: ex.post(lambda: seen.append(threading.get_ident())))
    poster.start()
    poster.join()
    ex.close()
    assert seen == [poster.ident]


def test_work_landing_runs_after_what_was_posted_before_it():
    """Order holds: what landed while another thread held the work runs before what lands next."""
    ex, seen = Executor("t", where_it_lands=True), []
    holding, release = threading.Event(), threading.Event()

    def hold() -> None:
        holding.set()
        release.wait(5)
        seen.append(0)

    holder = threading.Thread(target=lambda: ex.post(hold))
    holder.start()
    assert holding.wait(5)
    ex.post(seen.append, 1)  # the holder has the work: these wait for it
    ex.post(seen.append, 2)
    release.set()
    holder.join()
    ex.post(seen.append, 3)
    assert seen == [0, 1, 2, 3]


def test_work_landing_from_many_threads_never_overlaps():
    """One owner: however many callback threads land work at once, one piece runs at a time."""
    ex, running, overlaps, done = Executor("t", where_it_lands=True), [0], [], []
    ex.spin_in_thread()

    def work() -> None:
        running[0] += 1
        if running[0] > 1:
            overlaps.append(1)
        time.sleep(0.0005)  # widens the window two pieces would need to overlap in
        running[0] -= 1
        done.append(1)

    posters = [threading.Thread(target=lambda: [ex.post(work) for _ in range(50)]) for _ in range(4)]
    for p in posters:
        p.start()
    for p in posters:
        p.join()
    assert wait_until(lambda: len(done) == 200, 10)
    ex.close()
    assert overlaps == []


def test_a_condition_met_by_work_run_elsewhere_ends_the_wait():
    """A spin_until whose condition work on a callback's thread meets returns at once, not at its timeout."""
    ex, box = Executor("t", where_it_lands=True), []
    threading.Timer(0.05, lambda: ex.post(box.append, 1)).start()
    t0 = time.monotonic()
    assert ex.spin_until(lambda: bool(box), 30)
    assert time.monotonic() - t0 < 10


def test_a_timer_set_by_work_run_elsewhere_fires_though_the_spinner_already_waits():
    """The paced env and the camera set timers from a report's handler: the spinner, asleep until
    a later timer, wakes for the new one."""
    ex, fired = Executor("t", where_it_lands=True), []
    ex.every(60, lambda: None)  # the spinner sleeps up to a minute for this one
    ex.spin_in_thread()
    threading.Thread(target=lambda: ex.post(lambda: ex.after(0.01, lambda: fired.append(1)))).start()
    assert wait_until(lambda: fired == [1], 10)
    ex.close()


def test_a_call_from_another_thread_while_nobody_spins_holds_the_work():
    """Closing the env (its last call) while a callback's work runs waits for that work."""
    ex, order = Executor("t", where_it_lands=True), []
    started = threading.Event()

    def slow() -> None:
        started.set()
        time.sleep(0.05)
        order.append("work")

    t = threading.Thread(target=lambda: ex.post(slow))
    t.start()
    assert started.wait(5)
    ex.call(lambda: order.append("call"))
    t.join()
    assert order == ["work", "call"]
