"""Admission of requests (issue #18): bounded work, bounded memory and an answer for every
request, whatever a client sends.

A transport callback must return quickly: once Zenoh's receive side waits for one, every
other key of the session waits too (docs/architecture.md §9), and with replies blocked behind
it Zenoh closes the flooding client's link after 5 s, its requests unanswered. So callbacks
only *admit*: a request joins its key's lane, or is refused at once with the lane's depth.
The service's executor serves the lanes in turn on its spinning thread, a request from each
lane with work, so a flood on one key delays a call on another by at most one handler per busy
lane. Never where a request lands, not even on an executor that runs other work so: served on
the thread that admits it, requests would be served in the order they came, and a flood would
hold up every call behind it. A request that waited longer than ``max_wait`` is refused rather
than served late.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from dataclasses import dataclass
from typing import Callable

from transport.executor import Executor

__all__ = ["Admission", "AdmissionStats"]

Serve = Callable[[], None]
Refuse = Callable[[str], None]  # the refusal's reason, for the caller's error message


@dataclass
class _Job:
    serve: Serve
    refuse: Refuse
    size: int
    deadline: float


@dataclass
class AdmissionStats:
    served: int = 0
    refused_full: int = 0  # the lane or the byte budget was full when the request came
    refused_late: int = 0  # it waited past max_wait


class Admission:
    """Lanes of waiting requests (one per key), served in turn on ``executor``: each admitted
    request posts one turn, and each turn serves the lane whose turn it is."""

    def __init__(self, executor: Executor, *, lane_depth: int = 1024, max_bytes: int = 16 << 20,
                 max_wait: float = 1.0, clock: Callable[[], float] = time.monotonic) -> None:
        if lane_depth < 1 or max_bytes < 1 or max_wait <= 0:
            raise ValueError("lane_depth, max_bytes: must be >= 1; max_wait: must be > 0 s")
        self.executor = executor
        self.lane_depth, self.max_bytes, self.max_wait = lane_depth, max_bytes, max_wait
        self.stats = AdmissionStats()
        self._clock = clock
        self._lanes: dict[str, deque[_Job]] = {}
        self._turns: deque[str] = deque()  # lanes with work, in the order they are served
        self._bytes = 0
        self._closed = False
        self._lock = threading.Lock()  # admitting runs on the transport's threads, serving on the executor

    def submit(self, lane: str, size: int, serve: Serve, refuse: Refuse) -> None:
        """Queue ``serve`` on ``lane`` or call ``refuse(reason)`` now; never blocks."""
        with self._lock:
            queue = self._lanes.get(lane)
            if queue is None:
                queue = self._lanes[lane] = deque()
            if self._closed:
                reason = "the server is stopping"
            elif len(queue) >= self.lane_depth:
                reason = f"{len(queue)} requests already wait on this key (at most {self.lane_depth})"
            elif self._bytes + size > self.max_bytes:
                reason = (f"{self._bytes} bytes of requests already wait (at most {self.max_bytes}), "
                          f"{len(queue)} on this key")
            else:
                queue.append(_Job(serve, refuse, size, self._clock() + self.max_wait))
                self._bytes += size
                if len(queue) == 1:
                    self._turns.append(lane)
                reason = ""
            if reason:
                self.stats.refused_full += 1
        if reason:
            refuse(reason)
        else:
            self.executor.post_to_spinner(self._turn)  # served in turn by the spinning thread, never where it lands

    def depth(self) -> int:
        """Requests waiting now, on every lane."""
        with self._lock:
            return sum(len(q) for q in self._lanes.values())

    def _turn(self) -> None:
        with self._lock:
            if not self._turns:
                return  # refused by `close` meanwhile
            lane = self._turns.popleft()
            queue = self._lanes[lane]
            job = queue.popleft()
            self._bytes -= job.size
            if queue:
                self._turns.append(lane)  # its next request waits for the other lanes' turn
            late = self._clock() > job.deadline
            if late:
                self.stats.refused_late += 1
            else:
                self.stats.served += 1
            left = len(queue)
        try:
            if late:
                job.refuse(f"waited over {self.max_wait:g} s behind other requests ({left} still wait on this key)")
            else:
                job.serve()
        except Exception:  # a reply to a caller that is gone; serving goes on
            pass

    def close(self) -> None:
        """Refuse what still waits; further requests are refused at once."""
        with self._lock:
            self._closed = True
            waiting = [job for q in self._lanes.values() for job in q]
            for q in self._lanes.values():
                q.clear()
            self._turns.clear()
            self._bytes = 0
        for job in waiting:
            try:
                job.refuse("the server is stopping")
            except Exception:
                pass
