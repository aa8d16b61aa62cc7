"""The env's world thread: the one thread that touches its World (thesis §6.3: the env
server's synchronisation thread applies the box response once every robot is ready). The
service hands it the box response, the next round's layout and a camera's box pose; request
handlers keep to the service's bookkeeping and never wait behind a slow step (issue #16)."""

from __future__ import annotations

import queue
import threading
from concurrent.futures import Future
from types import SimpleNamespace
from typing import Any, Callable, TypeVar

from env_service.service import EnvService
from protocol.interfaces import ENV_INTERFACE
from protocol.models import Message

__all__ = ["EnvLoop", "env_front"]

T = TypeVar("T")
_Work = tuple[Callable[[], Any], "Future[Any] | None"]


class EnvLoop:
    def __init__(self, *, on_error: Callable[[BaseException], None] | None = None) -> None:
        self._on_error = on_error or (lambda _e: None)
        self._work: queue.SimpleQueue[_Work | None] = queue.SimpleQueue()
        self._closed = False
        self._gate = threading.Lock()  # nothing is queued after the stop
        self.thread = threading.Thread(target=self._run, name="env-world", daemon=True)
        self.thread.start()

    def post(self, work: Callable[[], None]) -> None:
        """Run ``work()`` on the world thread; don't wait."""
        self._put((work, None))

    def call(self, work: Callable[[], T]) -> T:
        """Run ``work()`` on the world thread and wait for its result (its exception is raised here)."""
        if threading.current_thread() is self.thread:
            return work()
        done: Future[T] = Future()
        self._put((work, done))
        return done.result()

    def _put(self, item: _Work) -> None:
        with self._gate:
            if self._closed:
                raise RuntimeError("the env's world thread has stopped")
            self._work.put(item)

    def _run(self) -> None:
        while (item := self._work.get()) is not None:
            work, done = item
            try:
                result = work()
            except BaseException as exc:  # the caller is told, or the wiring; the thread goes on
                if done is not None:
                    done.set_exception(exc)
                else:
                    self._on_error(exc)
                continue
            if done is not None:
                done.set_result(result)

    def close(self) -> None:
        with self._gate:
            if self._closed:
                return
            self._closed = True
            self._work.put(None)
        self.thread.join(timeout=10)


def env_front(service: EnvService) -> SimpleNamespace:
    """What the env serves: each read-only method of envServerInterface answered from a frozen
    view of the service (`EnvView`), every other one by the service itself."""
    methods: dict[str, Callable[[Message], Message]] = {}
    for meth in ENV_INTERFACE.methods:
        if meth.read_only:
            methods[meth.name] = lambda req, name=meth.name: getattr(service.view(), name)(req)
        else:
            methods[meth.name] = getattr(service, meth.name)
    return SimpleNamespace(**methods)
