"""Typed RPC over a `Transport`: a service object's methods become request handlers; a
client (`EnvClient`, `RobotClient`: an interface of `protocol.interfaces` bound to a
transport) calls them as typed methods with per-call timeouts and bounded retries; a remote
failure arrives as a `RemoteError` carrying the server's message."""

from __future__ import annotations

import logging
import time
from typing import Any, Callable, TypeVar

from protocol.codec import DecodeError, decode, encode
from protocol.interfaces import EnvServerInterface, Interface, Method, RobotServerInterface
from protocol.models import EMPTY, ErrorKind, ErrorReply, Message
from transport.trace import Tracer
from transport.base import Handle, Reply, Transport
from transport.executor import Executor

__all__ = ["ServiceError", "RemoteError", "Unreachable", "CallTimeout", "serve_interface", "Client", "EnvClient",
           "RobotClient"]

log = logging.getLogger(__name__)

Rep = TypeVar("Rep", bound=Message)


class ServiceError(Exception):
    """Raised by a service method for a request it refuses (unknown id, wrong phase, …).

    The caller receives it as a `RemoteError` of the same ``kind``; nothing changed.
    """

    def __init__(self, kind: ErrorKind, message: str) -> None:
        super().__init__(message)
        self.kind = kind


class RemoteError(Exception):
    """A call that failed at the far end or on the way."""

    def __init__(self, kind: ErrorKind, message: str, method: str = "") -> None:
        super().__init__(f"{method}: {kind}: {message}" if method else f"{kind}: {message}")
        self.kind = kind
        self.remote_message = message
        self.method = method


class Unreachable(RemoteError):
    """Nobody answered (no such service, or it is gone)."""


class CallTimeout(RemoteError):
    """The request was delivered but its reply never came: the far end may have acted on it,
    so only idempotent methods are retried after one."""


def _error(kind: str, message: str, method: str) -> Reply:
    return Reply(False, encode(ErrorReply(kind=kind, message=message, method=method)))


def _dispatch(meth: Method[Any, Any], fn: Callable[[Message], Message], payload: bytes,
              trace: Tracer | None) -> Reply:
    """Decode the request, run the method, encode its reply; every failure becomes an error reply."""
    t0 = time.perf_counter() if trace is not None else 0.0
    try:
        result = fn(decode(payload, meth.request))
        if not isinstance(result, meth.reply):
            raise TypeError(f"{meth.name} returned {type(result).__name__}, not {meth.reply.__name__}")
        reply = Reply(True, encode(result))
    except DecodeError as exc:
        log.warning("%s: refused a malformed request: %s", meth.name, exc)
        reply = _error(ErrorKind.BAD_REQUEST, str(exc), meth.name)
    except ServiceError as exc:  # the protocol's own refusals (wrong phase, not a member): routine
        log.debug("%s: %s: %s", meth.name, exc.kind.value, exc)
        reply = _error(exc.kind, str(exc), meth.name)
    except Exception as exc:  # a service bug must not kill the server; the caller is told
        log.error("%s failed", meth.name, exc_info=exc)
        reply = _error(ErrorKind.INTERNAL, f"{type(exc).__name__}: {exc}", meth.name)
    if trace is not None:
        trace(meth.name, reply.ok, (time.perf_counter() - t0) * 1e6, time.time())
    return reply


def _scoped(fn: Callable[[Message], Message], rid: int, name: str) -> Callable[[Message], Message]:
    """``fn`` on robot ``rid``'s own key: a request naming another robot is refused there."""
    def checked(req: Message) -> Message:
        if getattr(req, "robot_id", None) != rid:
            raise ServiceError(ErrorKind.BAD_REQUEST, f"{name}: robot_id {getattr(req, 'robot_id', None)} on robot "
                                                      f"{rid}'s key; a robot acts only for itself")
        return fn(req)
    return checked


def serve_interface(transport: Transport, interface: type[Interface], impl: object, key_of: Callable[[str], str], *,
                    trace: Tracer | None = None, robots: range = range(0), executor: Executor | None = None
                    ) -> Handle:
    """Serve every method of ``interface`` from ``impl`` (methods named as in the interface) with
    one wildcard queryable, ``key_of("**")``. The robot-scoped methods are also served for each
    robot of ``robots`` on its own key, ``key_of(method)/robot/<id>``. A request on a key of no
    method gets a bad_request reply naming it."""
    routes: dict[str, tuple[Method[Any, Any], Callable[[Message], Message]]] = {}
    for meth in interface.methods:
        fn = getattr(impl, meth.name, None)
        if fn is None:
            raise TypeError(f"{type(impl).__name__} does not implement {interface.java}.{meth.java} ({meth.name})")
        routes[key_of(meth.name)] = (meth, fn)
        if meth.robot_scoped:
            for rid in robots:
                routes[f"{key_of(meth.name)}/robot/{rid}"] = (meth, _scoped(fn, rid, meth.name))

    def handle(key: str, payload: bytes) -> Reply:
        route = routes.get(key)
        if route is None:
            return _error(ErrorKind.BAD_REQUEST, f"{key}: no method of {interface.java} is served on this key", "")
        return _dispatch(route[0], route[1], payload, trace)

    return transport.serve(key_of("**"), handle, executor)


class Client:
    """Calls one remote object. Requests that found nobody are retried (they were not
    delivered); a timeout is retried only for idempotent methods. `EnvClient` and
    `RobotClient` give its calls as typed methods; `call` goes by a method's name (tools)."""

    def __init__(self, transport: Transport, interface: type[Interface], key_of: Callable[[str], str], *,
                 timeout: float = 2.0, retries: int = 2, backoff: float = 0.02) -> None:
        if timeout <= 0:
            raise ValueError(f"timeout: must be > 0 seconds, got {timeout}")
        if retries < 0:
            raise ValueError(f"retries: must be >= 0, got {retries}")
        self.transport, self.interface, self.key_of = transport, interface, key_of
        self.timeout, self.retries, self.backoff = timeout, retries, backoff
        self._keys = {meth.name: key_of(meth.name) for meth in interface.methods}
        self.retried = 0  # attempts repeated after no reply (what a lossy link costs; the monitor shows it)
        self.unreachable = 0  # calls that found no reply after every retry

    def call(self, name: str, request: Message | None = None, *, timeout: float | None = None) -> Message:
        """The method named ``name`` (`KeyError` if the interface has none)."""
        return self.invoke(self.interface.method(name), request, timeout)

    def invoke(self, meth: Method[Any, Rep], request: Message | None, timeout: float | None) -> Rep:
        """One call of ``meth``: its reply, or a `RemoteError` saying what went wrong and where."""
        name, key = meth.name, self._keys[meth.name]
        request = EMPTY if request is None else request
        if not isinstance(request, meth.request):
            raise TypeError(f"{name} takes {meth.request.__name__}, not {type(request).__name__}")
        payload = encode(request)
        wait = self.timeout if timeout is None else timeout
        reply: Reply | None = None
        for attempt in range(self.retries + 1):
            if attempt:
                self.retried += 1
            reply = self.transport.request(key, payload, wait)
            if reply is None:
                if attempt < self.retries:
                    time.sleep(min(self.backoff * (2 ** attempt), 0.5))
                continue
            if reply.ok or not meth.idempotent or not (_is_timeout(reply) or _is_overloaded(reply)):
                break
            if attempt < self.retries and _is_overloaded(reply):  # nothing was done: try again after a pause
                time.sleep(min(self.backoff * (2 ** attempt), 0.5))
        if reply is None:
            self.unreachable += 1
            raise Unreachable(ErrorKind.UNREACHABLE, f"no reply on {key}", name)
        if not reply.ok and _is_timeout(reply):
            self.unreachable += 1
            raise CallTimeout(ErrorKind.TIMEOUT, f"no reply on {key} within {wait:g} s", name)
        if not reply.ok:
            try:
                err = decode(reply.payload, ErrorReply)
            except DecodeError:
                raise RemoteError(ErrorKind.TRANSPORT, reply.payload.decode(errors="replace"), name) from None
            raise RemoteError(err.kind, err.message, err.method or name)
        try:
            return decode(reply.payload, meth.reply)
        except DecodeError as exc:
            raise RemoteError(ErrorKind.BAD_REPLY, str(exc), name) from None


class EnvClient(EnvServerInterface, Client):
    """envServerInterface's client: ``env.get_box_pose().pose``, ``env.set_robot_ready(RobotId(…))``."""

    def __init__(self, transport: Transport, key_of: Callable[[str], str], **options: Any) -> None:
        Client.__init__(self, transport, EnvServerInterface, key_of, **options)


class RobotClient(RobotServerInterface, Client):
    """robotServerInterface's client: ``peer.receive_robot_action_list(ActionList(…))``, ``robot.awake_me()``."""

    def __init__(self, transport: Transport, key_of: Callable[[str], str], **options: Any) -> None:
        Client.__init__(self, transport, RobotServerInterface, key_of, **options)


def _is_overloaded(reply: Reply) -> bool:
    try:
        return decode(reply.payload, ErrorReply).kind == ErrorKind.OVERLOADED
    except DecodeError:
        return False


def _is_timeout(reply: Reply) -> bool:
    try:
        return decode(reply.payload, ErrorReply).kind == ErrorKind.TIMEOUT
    except DecodeError:
        return reply.payload.strip().lower() == b"timeout"
