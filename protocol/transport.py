"""The transport seam (after httpx's transport interface): request/reply and
publish/subscribe over raw bytes. `InProcessTransport` runs services in the caller's
process for unit tests and the trainer; `protocol.zenoh_transport` is the real one."""

from __future__ import annotations

import threading
from abc import ABC, abstractmethod
from typing import Callable, NamedTuple, Protocol

__all__ = ["Reply", "Handle", "Transport", "InProcessTransport", "key_matches"]


class Reply(NamedTuple):
    """A raw reply: ``ok`` False means ``payload`` is an encoded error."""

    ok: bool
    payload: bytes


class Handle(Protocol):
    def close(self) -> None: ...


Handler = Callable[[bytes], Reply]
Listener = Callable[[str, bytes], None]


class Transport(ABC):
    @abstractmethod
    def serve(self, key: str, handler: Handler) -> Handle:
        """Answer requests on the concrete ``key``."""

    @abstractmethod
    def request(self, key: str, payload: bytes, timeout: float) -> Reply | None:
        """One request; None when nobody serves ``key`` (the request was not delivered)."""

    @abstractmethod
    def publish(self, key: str, payload: bytes) -> None: ...

    @abstractmethod
    def subscribe(self, key_expr: str, listener: Listener) -> Handle: ...

    def close(self) -> None:
        """Release the transport; further use is an error."""


def key_matches(expr: str, key: str) -> bool:
    """Zenoh key-expression matching for ``*`` (one chunk) and ``**`` (any number of chunks)."""
    pat, parts = expr.split("/"), key.split("/")

    def match(i: int, j: int) -> bool:
        if i == len(pat):
            return j == len(parts)
        if pat[i] == "**":
            return any(match(i + 1, k) for k in range(j, len(parts) + 1))
        if j == len(parts):
            return False
        return (pat[i] == "*" or pat[i] == parts[j]) and match(i + 1, j + 1)

    return match(0, 0)


class _Closer:
    def __init__(self, fn: Callable[[], None]) -> None:
        self._fn = fn

    def close(self) -> None:
        self._fn()


class InProcessTransport(Transport):
    """Services and clients in one process: a request calls the handler directly."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._handlers: dict[str, Handler] = {}
        self._listeners: list[tuple[str, Listener]] = []

    def serve(self, key: str, handler: Handler) -> Handle:
        with self._lock:
            if key in self._handlers:
                raise ValueError(f"key {key!r} is already served")
            self._handlers[key] = handler
        return _Closer(lambda: self._handlers.pop(key, None))

    def request(self, key: str, payload: bytes, timeout: float) -> Reply | None:
        handler = self._handlers.get(key)
        return None if handler is None else handler(payload)

    def publish(self, key: str, payload: bytes) -> None:
        for expr, listener in list(self._listeners):
            if key_matches(expr, key):
                listener(key, payload)

    def subscribe(self, key_expr: str, listener: Listener) -> Handle:
        entry = (key_expr, listener)
        with self._lock:
            self._listeners.append(entry)
        return _Closer(lambda: self._listeners.remove(entry) if entry in self._listeners else None)
