"""RPC tracing (docs/architecture.md §5, ``sqkf/<world>/trace/<service>``): one entry per call served,
gathered by a `TraceBuffer` and published as a `TraceBatch` a few times a second, so a
call pays a tuple append, not a publication."""

from __future__ import annotations

import threading
from typing import Callable

from protocol.models import TraceBatch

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
            index: dict[str, int] = {}
            calls = tuple(index.setdefault(m, len(index)) for m, _, _, _ in events)
            # our own measurements: built unvalidated off the request path; receivers validate
            self.publish(TraceBatch.model_construct(
                service=self.service, methods=tuple(index), calls=calls, ok=tuple(e[1] for e in events),
                latency_us=tuple(e[2] for e in events), at=tuple(e[3] for e in events)))
