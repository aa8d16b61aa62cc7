"""Admission of requests (issue #18): bounded work, bounded memory and an answer for every
request, whatever a client sends.

A Zenoh callback must return quickly: each queryable has one callback thread fed by a
256-slot queue, and once that queue is full Zenoh's receive side waits, so one flooded key
stalls every other key of the session (docs/architecture.md §9). With replies
blocked behind it, Zenoh closes the flooding client's link after 5 s and its requests end
unanswered. So callbacks only *admit*: a request joins its key's lane, or is refused at
once with the lane's depth. One worker serves the lanes in turn, a request from each lane
with work, so a flood on one key delays a call on another by at most one handler per busy
lane. A request that waited longer than ``max_wait`` is refused rather than served late.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from dataclasses import dataclass
from typing import Callable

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
    """Lanes of waiting requests (one per key) served in turn by one worker thread."""

    def __init__(self, *, lane_depth: int = 1024, max_bytes: int = 16 << 20, max_wait: float = 1.0,
                 name: str = "serve", clock: Callable[[], float] = time.monotonic) -> None:
        if lane_depth < 1 or max_bytes < 1 or max_wait <= 0:
            raise ValueError("lane_depth, max_bytes: must be >= 1; max_wait: must be > 0 s")
        self.lane_depth, self.max_bytes, self.max_wait = lane_depth, max_bytes, max_wait
        self.stats = AdmissionStats()
        self._clock = clock
        self._lanes: dict[str, deque[_Job]] = {}
        self._turns: deque[str] = deque()  # lanes with work, in the order they are served
        self._bytes = 0
        self._closed = False
        self._cond = threading.Condition()
        self._thread = threading.Thread(target=self._run, name=f"{name}-admission", daemon=True)
        self._thread.start()

    def submit(self, lane: str, size: int, serve: Serve, refuse: Refuse) -> None:
        """Queue ``serve`` on ``lane`` or call ``refuse(reason)`` now; never blocks."""
        reason = ""
        with self._cond:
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
                    self._cond.notify()
                return
            self.stats.refused_full += 1
        refuse(reason)

    def depth(self) -> int:
        """Requests waiting now, on every lane."""
        with self._cond:
            return sum(len(q) for q in self._lanes.values())

    def _next(self) -> tuple[_Job, int] | None:
        with self._cond:
            while not self._turns and not self._closed:
                self._cond.wait()
            if not self._turns:
                return None
            lane = self._turns.popleft()
            queue = self._lanes[lane]
            job = queue.popleft()
            self._bytes -= job.size
            if queue:
                self._turns.append(lane)  # its next request waits for the other lanes' turn
            return job, len(queue)

    def _run(self) -> None:
        while (item := self._next()) is not None:
            job, left = item
            try:
                if self._clock() > job.deadline:
                    self.stats.refused_late += 1
                    job.refuse(f"waited over {self.max_wait:g} s behind other requests ({left} still wait on "
                               "this key)")
                else:
                    self.stats.served += 1
                    job.serve()
            except Exception:  # a reply to a caller that is gone; the worker goes on
                pass

    def close(self) -> None:
        """Refuse what still waits and stop the worker."""
        with self._cond:
            self._closed = True
            waiting = [job for q in self._lanes.values() for job in q]
            for q in self._lanes.values():
                q.clear()
            self._turns.clear()
            self._bytes = 0
            self._cond.notify_all()
        for job in waiting:
            try:
                job.refuse("the server is stopping")
            except Exception:
                pass
        self._thread.join(timeout=5)
