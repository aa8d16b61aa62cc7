"""The transport seam (after httpx's transport interface): request/reply, publish/subscribe
and liveliness over raw bytes. `transport.inprocess` runs services in the caller's process
for unit tests and the in-process harness; `transport.zenoh_session` is the real one."""

from __future__ import annotations

import functools
import threading
from abc import ABC, abstractmethod
from typing import TYPE_CHECKING, Callable, NamedTuple, Protocol

if TYPE_CHECKING:
    from transport.executor import Executor

__all__ = ["Reply", "TIMED_OUT", "Handle", "Presence", "PresenceSet", "Transport", "Closer", "key_matches", "on"]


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


Handler = Callable[[str, bytes], Reply]  # (the request's concrete key, its payload) → the reply
Listener = Callable[[str, bytes], None]
PresenceListener = Callable[[str, bool], None]


class Transport(ABC):
    """Where the callbacks run: given an ``executor`` (`transport.executor.Executor`), a handler,
    listener or watch runs there, one at a time with the executor's other work; without one, on a
    thread of the transport's own (the in-process transport: the sender's)."""

    @abstractmethod
    def serve(self, key_expr: str, handler: Handler, executor: Executor | None = None) -> Handle:
        """Answer requests on every key ``key_expr`` matches (``…/rpc/**``: one server for an
        interface); the handler is given each request's own key."""

    @abstractmethod
    def request(self, key: str, payload: bytes, timeout: float) -> Reply | None:
        """One request; None when nobody serves ``key`` (the request was not delivered),
        `TIMED_OUT` when it was but no reply came within ``timeout``."""

    def request_nowait(self, key: str, payload: bytes) -> None:
        """A request whose reply nobody waits for (a wake-up): it goes out, its reply is dropped."""
        self.request(key, payload, 2.0)

    @abstractmethod
    def publish(self, key: str, payload: bytes) -> None: ...

    @abstractmethod
    def subscribe(self, key_expr: str, listener: Listener, executor: Executor | None = None) -> Handle: ...

    @abstractmethod
    def declare_token(self, key: str) -> Handle:
        """Announce this process under ``key`` until the handle (or the transport) closes."""

    @abstractmethod
    def watch(self, key_expr: str, on_change: PresenceListener | None = None,
              executor: Executor | None = None) -> Presence:
        """Follow the tokens under ``key_expr``; ``on_change(key, alive)`` for those alive now
        and for every change after."""

    def wait_for_subscribers(self, key: str, timeout: float) -> bool:
        """Block until some subscriber matches ``key`` or ``timeout`` s pass."""
        return True

    def close(self) -> None:
        """Release the transport; further use is an error."""


def on(executor: Executor | None, fn: Callable[..., None]) -> Callable[..., None]:
    """``fn`` as a transport callback: posted to ``executor``, or called where it lands without one."""
    if executor is None:
        return fn
    return functools.partial(executor.post, fn)  # no Python frame of its own on a step's path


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


class Closer:
    """A `Handle` that runs a function when closed."""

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
