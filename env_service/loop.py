"""One thread owns the env's World: request handlers and presence callbacks hand it their
work and wait only for their own, and read-only calls are answered from the view it takes
after every change, so a slow physics step holds up no reader (thesis §6.3: the env server's
synchronisation thread; issue #16)."""

from __future__ import annotations

import queue
import threading
from concurrent.futures import Future
from types import SimpleNamespace
from typing import Any, Callable, TypeVar

from env_service.service import EnvService
from env_service.view import EnvView
from protocol.interfaces import ENV_INTERFACE
from protocol.models import Message

__all__ = ["EnvLoop", "env_front", "direct_front"]

T = TypeVar("T")
_Work = tuple[Callable[..., Any], tuple[Any, ...], "Future[Any] | None"]


class EnvLoop:
    def __init__(self, service: EnvService, *, on_error: Callable[[BaseException], None] | None = None) -> None:
        self.service = service
        self.view: EnvView = service.view()  # replaced, never changed: readers need no lock
        self._on_error = on_error or (lambda _e: None)
        self._work: queue.SimpleQueue[_Work | None] = queue.SimpleQueue()
        self._closed = False
        self._gate = threading.Lock()  # nothing is queued after the stop
        self._thread = threading.Thread(target=self._run, name="env-loop", daemon=True)
        self._thread.start()

    def call(self, fn: Callable[..., T], *args: Any) -> T:
        """Run ``fn(*args)`` on the loop and wait for its result (its exception is raised here)."""
        if threading.current_thread() is self._thread:
            raise RuntimeError("EnvLoop.call from the loop itself would wait for ever")
        done: Future[T] = Future()
        self._put((fn, args, done))
        return done.result()

    def post(self, fn: Callable[..., Any], *args: Any) -> None:
        """Run ``fn(*args)`` on the loop without waiting (liveliness callbacks must not block)."""
        self._put((fn, args, None))

    def _put(self, work: _Work) -> None:
        with self._gate:
            if self._closed:
                raise RuntimeError("the env's loop has stopped")
            self._work.put(work)

    def _run(self) -> None:
        while (work := self._work.get()) is not None:
            fn, args, done = work
            try:
                result = fn(*args)
            except BaseException as exc:  # the caller is told; the loop goes on
                self.view = self.service.view()
                if done is not None:
                    done.set_exception(exc)
                else:
                    self._on_error(exc)
                continue
            self.view = self.service.view()
            if done is not None:
                done.set_result(result)  # the reply goes out now; what it completed runs next
            try:
                if self.service.run_pending():
                    self.view = self.service.view()
            except BaseException as exc:
                self.view = self.service.view()
                self._on_error(exc)

    def close(self) -> None:
        with self._gate:
            if self._closed:
                return
            self._closed = True
            self._work.put(None)
        self._thread.join(timeout=10)


def env_front(loop: EnvLoop) -> SimpleNamespace:
    """What the env serves: each read-only method of envServerInterface from the loop's
    latest view, every other one run on the loop."""
    return _front(lambda: loop.view, lambda fn, req: loop.call(fn, req), loop.service)


def direct_front(service: EnvService) -> SimpleNamespace:
    """The same methods on the caller's thread: for a service that one thread drives alone
    (unit tests, the in-process harness)."""
    def run(fn: Callable[[Message], Message], req: Message) -> Message:
        try:
            return fn(req)
        finally:
            service.run_pending()
    return _front(service.view, run, service)


def _front(view: Callable[[], EnvView], run: Callable[[Callable[[Message], Message], Message], Message],
           service: EnvService) -> SimpleNamespace:
    methods: dict[str, Callable[[Message], Message]] = {}
    for meth in ENV_INTERFACE.methods:
        if meth.read_only:
            methods[meth.name] = lambda req, name=meth.name: getattr(view(), name)(req)
        else:
            methods[meth.name] = lambda req, fn=getattr(service, meth.name): run(fn, req)
    return SimpleNamespace(**methods)
