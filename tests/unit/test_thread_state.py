"""The thread states kept for Zenoh's threads are bounded (transport.thread_state; §6.3's
processes run for a whole session, so what they keep per thread must not grow without end)."""

from __future__ import annotations

import threading

from transport import thread_state


def test_thread_states_are_kept_for_at_most_most_kept_threads(monkeypatch):
    """Beyond MOST_KEPT threads, a callback runs as it would without keeping (its state is its own)."""
    monkeypatch.setattr(thread_state, "MOST_KEPT", 2)
    monkeypatch.setattr(thread_state, "_kept", set())
    calls: list[int] = []
    callback = thread_state.kept_on_its_thread(lambda n: calls.append(n))
    alive = threading.Barrier(4)  # all four live at once: no two share an ident

    def run(n: int) -> None:
        callback(n)
        alive.wait(10)

    threads = [threading.Thread(target=run, args=(n,)) for n in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(10)
    assert sorted(calls) == [0, 1, 2, 3]
    assert len(thread_state._kept) == 2
