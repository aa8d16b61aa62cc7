"""The in-memory transport (as httpx's ``MockTransport``): services and clients in one process,
each service's callbacks on its own executor. Unit tests and the in-process harness
(`sqkf.inprocess`) run on it."""

from __future__ import annotations

import threading
from typing import TYPE_CHECKING

from transport.base import (TIMED_OUT, Closer, Handle, Handler, Listener, Presence, PresenceListener, PresenceSet,
                            Reply, Transport, key_matches, on)

if TYPE_CHECKING:
    from transport.executor import Executor

__all__ = ["InProcessTransport"]


class InProcessTransport(Transport):
    """Services and clients in one process. A request runs its handler on the server's executor
    and waits for it (inline when the caller is that executor, or when the server has none); a
    publication reaches each subscriber on its executor."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._servers: list[tuple[str, Handler, Executor | None]] = []
        self._routes: dict[str, tuple[Handler, Executor | None] | None] = {}  # key → its server, once looked up
        self._listeners: list[tuple[str, Listener]] = []
        self._fanout: dict[str, list[Listener]] = {}  # key → the listeners it reaches, once looked up
        self._tokens: dict[str, int] = {}  # key → how many declared it
        self._watches: list[tuple[str, PresenceSet]] = []

    def serve(self, key_expr: str, handler: Handler, executor: Executor | None = None) -> Handle:
        entry = (key_expr, handler, executor)
        with self._lock:
            if any(expr == key_expr for expr, _, _ in self._servers):
                raise ValueError(f"key {key_expr!r} is already served")
            self._servers.append(entry)
            self._routes.clear()

        def close() -> None:
            with self._lock:
                if entry in self._servers:
                    self._servers.remove(entry)
                self._routes.clear()

        return Closer(close)

    def _route(self, key: str) -> tuple[Handler, Executor | None] | None:
        try:
            return self._routes[key]
        except KeyError:
            with self._lock:
                found = next(((h, ex) for expr, h, ex in self._servers if key_matches(expr, key)), None)
                self._routes[key] = found
            return found

    def request(self, key: str, payload: bytes, timeout: float) -> Reply | None:
        route = self._route(key)
        if route is None:
            return None
        handler, executor = route
        if executor is None:
            return handler(key, payload)
        try:
            return executor.call(lambda: handler(key, payload), timeout)
        except TimeoutError:
            return TIMED_OUT

    def request_nowait(self, key: str, payload: bytes) -> None:
        route = self._route(key)
        if route is not None:
            handler, executor = route
            on(executor, handler)(key, payload)

    def publish(self, key: str, payload: bytes) -> None:
        listeners = self._fanout.get(key)
        if listeners is None:
            with self._lock:
                listeners = self._fanout[key] = [li for expr, li in self._listeners if key_matches(expr, key)]
        for listener in listeners:
            listener(key, payload)

    def subscribe(self, key_expr: str, listener: Listener, executor: Executor | None = None) -> Handle:
        entry = (key_expr, on(executor, listener))
        with self._lock:
            self._listeners.append(entry)
            self._fanout.clear()

        def close() -> None:
            with self._lock:
                if entry in self._listeners:
                    self._listeners.remove(entry)
                self._fanout.clear()

        return Closer(close)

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

        return Closer(undeclare)

    def watch(self, key_expr: str, on_change: PresenceListener | None = None,
              executor: Executor | None = None) -> Presence:
        presence = PresenceSet(None if on_change is None else on(executor, on_change), lambda: self._unwatch(entry))
        entry: tuple[str, PresenceSet] = (key_expr, presence)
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
