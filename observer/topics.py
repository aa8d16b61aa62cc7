"""Inspection the ROS 2 way: ``sqkf topic list | echo KEY | hz KEY`` on a live world, and
``sqkf info FILE.mcap`` on a recording (what ``ros2 topic`` and ``ros2 bag info`` give).

The figures are pure functions of what arrived (`hz_figures`, `Tally`), so they are tested on
their own; the commands only subscribe and print."""

from __future__ import annotations

import json
import statistics
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable

from observer.zenoh_cli_codec import described
from protocol.codec import DecodeError, decode_any, peek_schema
from protocol.keys import Keys

__all__ = ["topic_key", "echo_line", "Tally", "HzFigures", "hz_figures", "RecordingInfo", "recording_info"]


def topic_key(world: str, key: str) -> str:
    """A key as given (``env/events``, ``robot/*/state``) under the world's root; a full key
    (``sqkf/…``) stays as it is."""
    return key if key.startswith("sqkf/") else f"{Keys(world).root}/{key.lstrip('/')}"


def echo_line(key: str, payload: bytes) -> str:
    """One message as one line of JSON: its key, schema, version and fields (or why it did not decode)."""
    return json.dumps({"key": key, **described(payload)}, separators=(",", ":"))


def _schema(payload: bytes) -> str:
    try:
        return peek_schema(payload)[0]
    except DecodeError:
        return "(undecodable)"


@dataclass
class Tally:
    """Messages, bytes and schemas per key (the span they came in is the caller's)."""

    counts: Counter[str] = field(default_factory=Counter)
    sizes: Counter[str] = field(default_factory=Counter)
    schemas: dict[str, dict[str, None]] = field(default_factory=dict)  # each key's schemas, in order seen

    def add(self, key: str, payload: bytes) -> None:
        self.counts[key] += 1
        self.sizes[key] += len(payload)
        self.schemas.setdefault(key, {})[_schema(payload)] = None

    def rows(self, span: float) -> list[tuple[str, str, int, float, float]]:
        """(key, its schemas, messages, messages/s, bytes/s) per key, sorted by key."""
        span = max(span, 1e-9)
        return [(k, "|".join(self.schemas[k]), n, n / span, self.sizes[k] / span) for k, n in sorted(self.counts.items())]


@dataclass(frozen=True)
class HzFigures:
    """What ``ros2 topic hz`` and ``bw`` say of a window of arrivals."""

    messages: int
    rate: float  # messages/s: (n − 1) over the time from the first to the last arrival
    min_gap: float  # seconds between arrivals: the shortest, the longest, and their spread (jitter)
    max_gap: float
    jitter: float
    bandwidth: float  # bytes/s over the same span

    def line(self) -> str:
        return (f"rate {self.rate:.1f} /s over {self.messages} messages; gap min {self.min_gap * 1e3:.2f} ms, "
                f"max {self.max_gap * 1e3:.2f} ms, jitter (std) {self.jitter * 1e3:.2f} ms; "
                f"{self.bandwidth / 1024:.1f} KiB/s")


def hz_figures(arrivals: Iterable[tuple[float, int]]) -> HzFigures | None:
    """Figures of (time, bytes) arrivals, in order; None for fewer than two (no gap to measure)."""
    seen = list(arrivals)
    if len(seen) < 2:
        return None
    gaps = [b[0] - a[0] for a, b in zip(seen, seen[1:])]
    span = max(seen[-1][0] - seen[0][0], 1e-9)
    return HzFigures(len(seen), (len(seen) - 1) / span, min(gaps), max(gaps),
                     statistics.pstdev(gaps), sum(size for _, size in seen[1:]) / span)


@dataclass(frozen=True)
class RecordingInfo:
    """What ``sqkf info`` says of a recording."""

    path: Path
    world: str
    messages: int
    duration: float  # seconds from the first message to the last
    start_ns: int
    per_key: list[tuple[str, str, int]]  # (key, its schemas, messages), by key
    rounds: int  # rounds that ended in the recording
    reached: int  # of them, the ones that reached the goal
    steps: int


def recording_info(path: Path | str) -> RecordingInfo:
    """Read a whole recording once (a damaged one as far as it can be read)."""
    from transport.mcap_log import read_log, read_metadata

    counts: Counter[str] = Counter()
    schemas: dict[str, dict[str, None]] = {}
    first = last = None
    rounds = reached = steps = 0
    for m in read_log(path):
        counts[m.key] += 1
        schemas.setdefault(m.key, {})[m.schema or "(undecodable)"] = None
        first = m.log_time_ns if first is None else first
        last = m.log_time_ns
        if m.schema == "StepEvent":
            steps += 1
        elif m.schema == "RoundEvent":
            rounds += 1
            try:
                reached += bool(getattr(decode_any(m.payload), "reached", False))
            except DecodeError:
                pass
    world = read_metadata(path).get("world", "(not recorded)")
    return RecordingInfo(Path(path), world, sum(counts.values()), ((last or 0) - (first or 0)) / 1e9, first or 0,
                         [(k, "|".join(schemas[k]), n) for k, n in sorted(counts.items())], rounds, reached, steps)
