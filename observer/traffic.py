"""Per-key message rate, bandwidth and last-seen age over a sliding window (what
``ros2 topic hz`` / ``bw`` report)."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

__all__ = ["KeyTraffic", "TrafficStats"]


@dataclass
class KeyTraffic:
    count: int = 0
    bytes: int = 0
    errors: int = 0
    last_seen: float = 0.0
    recent: deque[tuple[float, int]] = field(default_factory=deque)  # (time, size) within the window


@dataclass(frozen=True)
class TrafficRow:
    key: str
    rate: float  # messages per second over the window
    bandwidth: float  # bytes per second over the window
    age: float  # seconds since the last message
    count: int
    errors: int


class TrafficStats:
    def __init__(self, window: float = 5.0) -> None:
        if window <= 0:
            raise ValueError(f"window: must be > 0 seconds, got {window}")
        self.window = window
        self.keys: dict[str, KeyTraffic] = {}
        self.started: float | None = None

    def add(self, key: str, size: int, t: float, error: bool = False) -> None:
        if self.started is None:
            self.started = t
        k = self.keys.setdefault(key, KeyTraffic())
        k.count += 1
        k.bytes += size
        k.errors += error
        k.last_seen = t
        k.recent.append((t, size))
        self._trim(k, t)

    def _trim(self, k: KeyTraffic, now: float) -> None:
        while k.recent and k.recent[0][0] < now - self.window:
            k.recent.popleft()

    def rows(self, now: float) -> list[TrafficRow]:
        """One row per key, busiest first."""
        out = []
        # the messages of the last window over its length (shorter while less has been seen),
        # so a burst reads as the few messages it is, and a silent key decays to 0
        span = max(min(self.window, now - self.started), 1e-3) if self.started is not None else self.window
        for key, k in self.keys.items():
            self._trim(k, now)
            rate = len(k.recent) / span
            bw = sum(size for _, size in k.recent) / span
            out.append(TrafficRow(key, rate, bw, now - k.last_seen, k.count, k.errors))
        return sorted(out, key=lambda r: (-r.rate, r.key))
