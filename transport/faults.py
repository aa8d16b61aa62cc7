"""Unreliable communication on purpose (thesis §1.2: the channel as a white-noise
disturbance): a `Transport` wrapper that loses, delays, duplicates and reorders a given
fraction of what a process sends, so tests and users can show the protocol survives it.

Faults apply to what this process sends: its requests, the replies it receives (a lost
reply: the far end acted, the caller never heard) and its publications. A lost request
or reply costs the caller its full timeout, as on a real network. Draws come from a
seeded generator, so a process's fault pattern is reproducible from its seed.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from transport.base import TIMED_OUT, Handle, Handler, Listener, Presence, PresenceListener, Reply, Transport
from transport.executor import Executor

__all__ = ["FaultSpec", "FaultCounts", "FaultyTransport", "LinkOptions"]


class FaultSpec(BaseModel):
    """Fractions in [0, 1] of messages lost, delayed (by up to ``delay_ms``), sent twice and
    (publications only) held back behind the next one."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    drop: float = Field(0.0, ge=0, le=1)
    delay: float = Field(0.0, ge=0, le=1)
    duplicate: float = Field(0.0, ge=0, le=1)
    reorder: float = Field(0.0, ge=0, le=1)
    delay_ms: float = Field(20.0, ge=0, le=60_000)

    @classmethod
    def parse(cls, text: str) -> "FaultSpec":
        """``drop=0.05,delay=0.1,duplicate=0.01,reorder=0.01,delay_ms=30`` (any subset)."""
        names = set(cls.model_fields)
        values: dict[str, float] = {}
        for part in filter(None, (p.strip() for p in text.split(","))):
            name, sep, value = part.partition("=")
            name = name.strip()
            if not sep or name not in names:
                raise ValueError(f"faults: {part!r} is not NAME=VALUE with NAME one of {', '.join(sorted(names))}")
            try:
                values[name] = float(value)
            except ValueError:
                raise ValueError(f"faults: {name}={value!r} is not a number") from None
        return cls(**values)

    @property
    def any(self) -> bool:
        return bool(self.drop or self.delay or self.duplicate or self.reorder)


@dataclass
class FaultCounts:
    dropped: int = 0
    delayed: int = 0
    duplicated: int = 0
    reordered: int = 0
    by_kind: dict[str, int] = field(default_factory=dict)

    def summary(self) -> str:
        return (f"{self.dropped} dropped, {self.delayed} delayed, {self.duplicated} duplicated, "
                f"{self.reordered} reordered")


class FaultyTransport(Transport):
    """Wraps a real transport; everything not sent (serving, subscribing) passes through."""

    def __init__(self, inner: Transport, spec: FaultSpec, seed: int) -> None:
        self.inner, self.spec = inner, spec
        self.counts = FaultCounts()
        self._rng = np.random.default_rng(seed)
        self._lock = threading.Lock()  # one Generator shared by the caller's threads
        self._held: dict[str, bytes] = {}  # a publication held back, sent after the next on its key


    def _draw(self) -> tuple[float, float, float, float, float]:
        with self._lock:
            d = self._rng.random(5)
        return float(d[0]), float(d[1]), float(d[2]), float(d[3]), float(d[4])

    def _count(self, what: str, kind: str) -> None:
        with self._lock:
            setattr(self.counts, what, getattr(self.counts, what) + 1)
            self.counts.by_kind[kind] = self.counts.by_kind.get(kind, 0) + 1

    def _maybe_delay(self, roll: float, scale: float) -> None:
        if roll < self.spec.delay:
            self._count("delayed", "delay")
            time.sleep(scale * self.spec.delay_ms / 1000.0)

    def serve(self, key_expr: str, handler: Handler, executor: Executor | None = None) -> Handle:
        return self.inner.serve(key_expr, handler, executor)

    def subscribe(self, key_expr: str, listener: Listener, executor: Executor | None = None) -> Handle:
        return self.inner.subscribe(key_expr, listener, executor)

    def declare_token(self, key: str) -> Handle:
        return self.inner.declare_token(key)

    def watch(self, key_expr: str, on_change: PresenceListener | None = None,
              executor: Executor | None = None) -> Presence:
        return self.inner.watch(key_expr, on_change, executor)

    def wait_for_subscribers(self, key: str, timeout: float) -> bool:
        return self.inner.wait_for_subscribers(key, timeout)

    def request(self, key: str, payload: bytes, timeout: float) -> Reply | None:
        lose_req, lose_reply, dup, late, scale = self._draw()
        self._maybe_delay(late, scale)
        if lose_req < self.spec.drop:
            self._count("dropped", "request")
            time.sleep(timeout)  # nobody answers: the caller waits its timeout out
            return None
        t0 = time.monotonic()
        reply = self.inner.request(key, payload, timeout)
        if dup < self.spec.duplicate:
            self._count("duplicated", "request")
            self.inner.request(key, payload, timeout)  # the far end sees it twice; the second reply is lost
        if reply is not None and lose_reply < self.spec.drop:
            self._count("dropped", "reply")
            time.sleep(max(0.0, timeout - (time.monotonic() - t0)))
            return TIMED_OUT  # delivered, and maybe acted on: the caller must not take it for undelivered
        return reply

    def request_nowait(self, key: str, payload: bytes) -> None:
        lose, _, dup, late, scale = self._draw()
        self._maybe_delay(late, scale)
        if lose < self.spec.drop:
            self._count("dropped", "request")
            return
        self.inner.request_nowait(key, payload)
        if dup < self.spec.duplicate:
            self._count("duplicated", "request")
            self.inner.request_nowait(key, payload)

    def publish(self, key: str, payload: bytes) -> None:
        lose, dup, late, hold, scale = self._draw()
        if lose < self.spec.drop:
            self._count("dropped", "publication")
            return
        self._maybe_delay(late, scale)
        with self._lock:
            held = self._held.pop(key, None)
            holding = held is None and hold < self.spec.reorder
            if holding:
                self._held[key] = payload
        if holding:
            self._count("reordered", "publication")
            return
        self.inner.publish(key, payload)
        if held is not None:
            self.inner.publish(key, held)  # the held-back one arrives after its successor
        if dup < self.spec.duplicate:
            self._count("duplicated", "publication")
            self.inner.publish(key, payload)

    def close(self) -> None:
        with self._lock:
            held, self._held = self._held, {}
        for key, payload in held.items():
            self.inner.publish(key, payload)
        self.inner.close()


@dataclass(frozen=True)
class LinkOptions:
    """How a process talks over the bus: its RPC timeout and retries, and faults to inject."""

    rpc_timeout: float = 2.0
    rpc_retries: int = 2
    faults: FaultSpec | None = None
    fault_seed: int = 0

    def wrap(self, transport: Transport) -> Transport:
        """The transport as this process should use it (wrapped when faults are asked for)."""
        if self.faults is None or not self.faults.any:
            return transport
        return FaultyTransport(transport, self.faults, self.fault_seed)
