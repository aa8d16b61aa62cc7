"""RPC tracing (DESIGN §5, ``sqkf/<world>/trace/<service>``): one `TraceEvent` per call
served, gathered by a `TraceBuffer` and published as a `TraceBatch` a few times a second,
so a call pays a tuple append, not a publication."""

from __future__ import annotations

import threading
from typing import Callable

from protocol.models import TraceBatch, TraceEvent

__all__ = ["TraceBuffer", "Tracer"]

# What the RPC layer calls per request: (method, ok, latency in µs, wall-clock time served).
Tracer = Callable[[str, bool, float, float], None]


class TraceBuffer:
    def __init__(self, service: str, publish: Callable[[TraceBatch], None], max_events: int = 20_000) -> None:
        self.service, self.publish, self.max_events = service, publish, max_events
        self._events: list[tuple[str, bool, float, float]] = []
        self._lock = threading.Lock()
        self.dropped = 0

    def record(self, method: str, ok: bool, latency_us: float, at: float) -> None:
        if len(self._events) >= self.max_events:  # nobody flushes: keep memory bounded
            self.dropped += 1
            return
        self._events.append((method, ok, latency_us, at))

    def flush(self) -> None:
        with self._lock:
            events, self._events = self._events, []
        if events:
            # our own measurements: built unvalidated off the request path; receivers validate
            batch = TraceBatch.model_construct(service=self.service, events=tuple(
                TraceEvent.model_construct(method=m, ok=ok, latency_us=lat, at=at) for m, ok, lat, at in events))
            self.publish(batch)
