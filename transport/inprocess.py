"""The in-memory transport (as httpx's ``MockTransport``): services and clients in one process,
a request calling its handler directly, publications and liveliness delivered at once. Unit
tests and the in-process harness (`sqkf.inprocess`) run on it."""

from __future__ import annotations

import threading

from transport.base import (Closer, Handle, Handler, Listener, Presence, PresenceListener, PresenceSet, Reply,
                            Transport, key_matches)

__all__ = ["InProcessTransport"]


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
        return Closer(lambda: self._handlers.pop(key, None))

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
        return Closer(lambda: self._listeners.remove(entry) if entry in self._listeners else None)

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
