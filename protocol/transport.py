"""The transport seam (after httpx's transport interface): request/reply, publish/subscribe
and liveliness over raw bytes. `InProcessTransport` runs services in the caller's process
for unit tests and the trainer; `protocol.zenoh_transport` is the real one."""

from __future__ import annotations

import threading
from abc import ABC, abstractmethod
from typing import Callable, NamedTuple, Protocol

__all__ = ["Reply", "TIMED_OUT", "Handle", "Presence", "PresenceSet", "Transport", "InProcessTransport",
           "key_matches"]


class Reply(NamedTuple):
    """A raw reply: ``ok`` False means ``payload`` is an encoded error."""

    ok: bool
    payload: bytes


# A request that reached a server whose reply never came (Zenoh's own timeout error carries
# this payload): not the same as nobody serving the key, since the server may have acted.
TIMED_OUT = Reply(False, b"Timeout")


class Handle(Protocol):
    def close(self) -> None: ...


class Presence(Protocol):
    """Which liveliness tokens under a key expression are alive (a `Transport.watch`)."""

    def alive(self) -> set[str]: ...

    def wait_for(self, predicate: Callable[[set[str]], bool], timeout: float) -> bool: ...

    def close(self) -> None: ...


Handler = Callable[[bytes], Reply]
Listener = Callable[[str, bytes], None]
PresenceListener = Callable[[str, bool], None]


class Transport(ABC):
    @abstractmethod
    def serve(self, key: str, handler: Handler) -> Handle:
        """Answer requests on the concrete ``key``."""

    @abstractmethod
    def request(self, key: str, payload: bytes, timeout: float) -> Reply | None:
        """One request; None when nobody serves ``key`` (the request was not delivered),
        `TIMED_OUT` when it was but no reply came within ``timeout``."""

    @abstractmethod
    def publish(self, key: str, payload: bytes) -> None: ...

    @abstractmethod
    def subscribe(self, key_expr: str, listener: Listener) -> Handle: ...

    @abstractmethod
    def declare_token(self, key: str) -> Handle:
        """Announce this process under ``key`` until the handle (or the transport) closes."""

    @abstractmethod
    def watch(self, key_expr: str, on_change: PresenceListener | None = None) -> Presence:
        """Follow the tokens under ``key_expr``; ``on_change(key, alive)`` for those alive now
        and for every change after."""

    def wait_for_subscribers(self, key: str, timeout: float) -> bool:
        """Block until some subscriber matches ``key`` or ``timeout`` s pass."""
        return True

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


class PresenceSet:
    """The tokens alive under one key expression, with ``on_change(key, alive)`` on every
    change: what each transport's `watch` returns, fed by its own liveliness source."""

    def __init__(self, on_change: PresenceListener | None = None, on_close: Callable[[], None] | None = None) -> None:
        self._alive: set[str] = set()
        self._cond = threading.Condition()
        self._on_change, self._on_close = on_change, on_close

    def change(self, key: str, alive: bool) -> None:
        with self._cond:
            (self._alive.add if alive else self._alive.discard)(key)
            self._cond.notify_all()
        if self._on_change is not None:
            self._on_change(key, alive)

    def alive(self) -> set[str]:
        with self._cond:
            return set(self._alive)

    def wait_for(self, predicate: Callable[[set[str]], bool], timeout: float) -> bool:
        """Block until ``predicate(alive keys)`` holds or ``timeout`` seconds pass."""
        with self._cond:
            return self._cond.wait_for(lambda: predicate(self._alive), timeout)

    def close(self) -> None:
        if self._on_close is not None:
            self._on_close()


class InProcessTransport(Transport):
    """Services and clients in one process: a request calls the handler directly."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._handlers: dict[str, Handler] = {}
        self._listeners: list[tuple[str, Listener]] = []
        self._tokens: dict[str, int] = {}  # key → how many declared it
        self._watches: list[tuple[str, PresenceSet]] = []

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

    def wait_for_subscribers(self, key: str, timeout: float) -> bool:
        return any(key_matches(expr, key) for expr, _ in list(self._listeners))

    def declare_token(self, key: str) -> Handle:
        with self._lock:
            self._tokens[key] = self._tokens.get(key, 0) + 1
            came = self._tokens[key] == 1
        if came:
            self._announce(key, True)
        closed = threading.Event()

        def undeclare() -> None:
            if closed.is_set():
                return
            closed.set()
            with self._lock:
                self._tokens[key] -= 1
                went = self._tokens[key] == 0
                if went:
                    del self._tokens[key]
            if went:
                self._announce(key, False)

        return _Closer(undeclare)

    def watch(self, key_expr: str, on_change: PresenceListener | None = None) -> Presence:
        entry: tuple[str, PresenceSet] = (key_expr, PresenceSet(on_change, lambda: self._unwatch(entry)))
        with self._lock:
            self._watches.append(entry)
            now = [k for k in self._tokens if key_matches(key_expr, k)]
        for key in now:  # as Zenoh's history: the tokens alive already
            entry[1].change(key, True)
        return entry[1]

    def _unwatch(self, entry: tuple[str, PresenceSet]) -> None:
        with self._lock:
            if entry in self._watches:
                self._watches.remove(entry)

    def _announce(self, key: str, alive: bool) -> None:
        with self._lock:
            watches = [w for expr, w in self._watches if key_matches(expr, key)]
        for w in watches:
            w.change(key, alive)
