"""The `Transport` over Eclipse Zenoh (zenoh-python 1.10; docs/architecture.md §9).

Requests are queryables replied on their own concrete key; events are published with
``CongestionControl.BLOCK`` (the default DROP loses bursts); multicast scouting is
always off. One `ZenohTransport` owns one session and closes it.

Zenoh runs its I/O on several tokio runtimes (rx, tx, acceptor, net, app); every message
then crosses threads several times. On a small machine with a process per robot those
hand-offs dominate a round trip, so unless ``ZENOH_RUNTIME`` is set by the user we hand them
to the app runtime (zenoh-runtime's documented knob), by the role of the process's first
session. A router or a server (the env, also as a hub's client) hands over rx, acceptor and
net: a loopback get/queryable round trip fell from about 230 to 140 µs and SQKF steps/s rose
by a third here (benchmarks/bench_rpc.py). Its transmit runtime keeps its own thread: a receive task waits
when a callback's queue is full, and with every runtime handed over that wait held the
threads the replies needed, so a burst of 2,000 queries froze the session until Zenoh closed
the link 5 s later (issue #18). (Keeping the receive runtime apart instead also ended the
freeze, but then a subscriber declared after a publisher started missed every sample in
about one run of six.) A client (a robot) hands over the transmit runtime too, onto one
worker: what a robot's step receives and what it sends then never cross a thread (against
the router's runtimes everywhere, alternated in one sitting: 3 robots 1,116 → 1,192 steps/s,
10 robots 747 → 851; docs/benchmarks.md), and a robot's queryable admits its queries on that
worker, with no queue of its own to fill and hold it.

Every subscriber's callback of a service runs on Zenoh's own thread (``indirect=False``) and
hands its message to the service's executor (`transport.executor`), which runs it there if it
can: zenoh-python would otherwise give each entity a Python thread of its own, and each
message one thread hand-off more. A router's queryable (one per interface) keeps
zenoh-python's thread: its callback admits each query, and a flood of queries admitted on
Zenoh's receive thread would hold up every other client's. An entity declared without an
executor keeps zenoh-python's own callback thread.
"""

from __future__ import annotations

import functools
import json
import os
import threading
import time
from typing import Callable, Sequence

import zenoh

from protocol.codec import ENCODING, MAX_PAYLOAD, encode
from protocol.models import ErrorKind, ErrorReply
from transport.admission import Admission
from transport.base import Handle, Handler, Listener, PresenceListener, PresenceSet, Reply, Transport, on
from transport.executor import Executor
from transport.limits import ZENOH_LIMITS
from transport.thread_state import kept_on_its_thread

__all__ = ["make_config", "ZenohTransport", "LivelinessWatch", "RUNTIME"]

RECONNECT = {"period_init_ms": 250, "period_max_ms": 1000, "period_increase_factor": 2}
OPEN_SLICE = 0.5  # s a stoppable client waits for its router between looks at its stop
RUNTIME = "(rx: (handover: app), acc: (handover: app), net: (handover: app))"
# a client (a robot, a watcher) runs every runtime on one worker: what it receives and what it sends
# then never cross a thread (see the module's docstring for why a router does not)
CLIENT_RUNTIME = "(rx: (handover: app), acc: (handover: app), net: (handover: app), tx: (handover: app), app: (worker_threads: 1))"


_CHOSE = "SQKF_ZENOH_RUNTIME"  # set to the value we gave ZENOH_RUNTIME: a child then chooses its own
_runtime: str | None = None  # this process's, once its first config is made


def _choose_runtime(serves: bool) -> None:
    """Give Zenoh its runtimes by the role of the process's first session (before it opens: the
    runtimes are the process's from then on): one worker for a client that serves nobody but
    itself (a robot), the router's layout for a router, a peer or a server (the env, even as a
    hub's client). A ZENOH_RUNTIME the user set is kept; one a parent of ours chose for itself is
    not (the env is often started by a client)."""
    global _runtime
    if _runtime is not None:
        return
    given = os.environ.get("ZENOH_RUNTIME")
    if given is None or os.environ.get(_CHOSE) == given:
        given = os.environ["ZENOH_RUNTIME"] = os.environ[_CHOSE] = RUNTIME if serves else CLIENT_RUNTIME
    _runtime = given


def _one_worker() -> bool:
    """Does this process run Zenoh's runtimes on one worker (`CLIENT_RUNTIME`)?"""
    return _runtime == CLIENT_RUNTIME


def make_config(mode: str = "client", listen: Sequence[str] = (), connect: Sequence[str] = (),
                lease_ms: int | None = None, admin: bool = False, config_file: str | None = None,
                connect_timeout: float | None = None) -> zenoh.Config:
    """A session config with scouting off, explicit endpoints only and our resource limits
    (`transport.limits`).

    With ``config_file`` (a Zenoh JSON5 file, e.g. from ``deploy/``) that file is the base
    and only the endpoints given here are overridden.
    """
    if mode not in ("client", "peer", "router"):
        raise ValueError(f"mode: {mode!r} is not one of client, peer, router")
    _choose_runtime(serves=mode != "client" or admin)
    if config_file is not None:
        try:
            cfg = zenoh.Config.from_file(config_file)
        except Exception as exc:
            raise ValueError(f"zenoh config {config_file}: {exc}") from None
        if listen:
            cfg.insert_json5("listen/endpoints", json.dumps(list(listen)))
        if connect:
            cfg.insert_json5("connect/endpoints", json.dumps(list(connect)))
        if admin:
            cfg.insert_json5("adminspace/enabled", "true")
        if connect_timeout is not None:
            cfg.insert_json5("connect/timeout_ms", str(int(connect_timeout * 1000)))
        return cfg
    cfg = zenoh.Config()
    for path, value in ZENOH_LIMITS.items():
        cfg.insert_json5(path, json.dumps(value))
    cfg.insert_json5("mode", json.dumps(mode))
    cfg.insert_json5("listen/endpoints", json.dumps(list(listen)))
    cfg.insert_json5("connect/endpoints", json.dumps(list(connect)))
    cfg.insert_json5("scouting/multicast/enabled", "false")
    # open() otherwise waits 500 ms for scouting replies that cannot come with multicast off: every
    # process started half a second later for nothing (links to the endpoints given form at once)
    cfg.insert_json5("scouting/delay", "0")
    if mode == "client":
        cfg.insert_json5("connect/timeout_ms", str(int((connect_timeout or 10.0) * 1000)))
        # a link that came back is found within a second (Zenoh's own backoff grows to 4 s): a robot
        # behind a pillar rejoins at once (issue #31)
        cfg.insert_json5("connect/retry", json.dumps(RECONNECT))
    if lease_ms:
        cfg.insert_json5("transport/link/tx/lease", str(int(lease_ms)))
    if admin:
        cfg.insert_json5("adminspace/enabled", "true")
    return cfg


@functools.lru_cache(maxsize=1024)
def _refusal(key: str, reason: str) -> bytes:
    """The encoded `overloaded` reply; a burst repeats the same few, so they are built once."""
    return encode(ErrorReply(kind=ErrorKind.OVERLOADED, message=f"{key}: {reason}"))


class _Undeclare:
    def __init__(self, entity: object) -> None:
        self._entity = entity

    def close(self) -> None:
        try:
            self._entity.undeclare()  # type: ignore[attr-defined]
        except Exception:  # already gone with its session
            pass


class LivelinessWatch(PresenceSet):
    """The tokens alive under a key expression, from a Zenoh liveliness subscriber."""

    def __init__(self, session: zenoh.Session, key_expr: str, on_change: PresenceListener | None = None,
                 executor: Executor | None = None) -> None:
        super().__init__(None if on_change is None else on(executor, on_change), self._undeclare)
        self._sub = session.liveliness().declare_subscriber(key_expr, _callback(self._sample, executor), history=True)

    def _sample(self, sample: zenoh.Sample) -> None:
        self.change(str(sample.key_expr), sample.kind == zenoh.SampleKind.PUT)

    def _undeclare(self) -> None:
        try:
            self._sub.undeclare()
        except Exception:
            pass


def _callback(fn: Callable[[object], None], executor: Executor | None) -> zenoh.handlers.Callback:
    """``fn`` on Zenoh's own thread when it only hands work to an executor; else on a thread of its own."""
    return _on(fn, indirect=executor is None)


def _on(fn: Callable[[object], None], *, indirect: bool) -> zenoh.handlers.Callback:
    """A Zenoh callback; run on Zenoh's own thread (not ``indirect``), it keeps that thread's Python state."""
    return zenoh.handlers.Callback(fn if indirect else kept_on_its_thread(fn), indirect=indirect)


def _drop_reply(_reply: zenoh.Reply) -> None:
    """What a request nobody waits for does with its reply."""


class ZenohTransport(Transport):
    """``admission`` (keyword options of `Admission`) bounds what requests may wait and for how long."""

    def __init__(self, session: zenoh.Session, admission: dict[str, float] | None = None) -> None:
        self.session = session
        self._admission_options = admission or {}
        self._admissions: dict[int, Admission] = {}  # one per executor that serves
        self._serving: Executor | None = None  # serves what is declared without an executor (a thread of its own)
        self._publishers: dict[str, zenoh.Publisher] = {}
        self._lock = threading.Lock()
        self._closed = False
        self._entities: list[_Undeclare] = []  # dropping a token undeclares it: keep them until close
        self._encoding = zenoh.Encoding(ENCODING)  # parsed once, not per message
        self._drop_reply = _on(_drop_reply, indirect=False)

    def _keep(self, entity: object) -> "_Undeclare":
        handle = _Undeclare(entity)
        with self._lock:
            self._entities.append(handle)
        return handle

    @classmethod
    def open(cls, mode: str = "client", listen: Sequence[str] = (), connect: Sequence[str] = (),
             lease_ms: int | None = None, admin: bool = False, config_file: str | None = None,
             wait: float | None = None, stop: threading.Event | None = None) -> "ZenohTransport":
        """Open a session. A client waits up to ``wait`` s (10 by default) for its router, as a
        ROS 2 node waits for its peers; if none answers, a `ConnectionError` says where it looked.
        With ``stop``, a client waits in slices of `OPEN_SLICE` s and gives up with an
        `InterruptedError` once ``stop`` is set: a signal's handler cannot run while zenoh waits."""
        total = 10.0 if wait is None else wait
        deadline = time.monotonic() + total
        while True:
            left = deadline - time.monotonic()
            sliced = stop is not None and mode == "client" and left > OPEN_SLICE
            timeout = OPEN_SLICE if sliced else (None if wait is None and stop is None else max(left, 0.0))
            config = make_config(mode, listen, connect, lease_ms, admin, config_file, connect_timeout=timeout)
            try:
                return cls(zenoh.open(config))
            except zenoh.ZError as exc:
                unanswered = "Timeout" in str(exc) or "Unable to connect" in str(exc)
                if unanswered and stop is not None and stop.is_set():
                    raise InterruptedError("stopped while waiting for the router") from None
                if sliced and unanswered:
                    continue
                where = (", ".join(connect) or (f"listening on {', '.join(listen)}" if listen else "")
                         or (f"the endpoints of {config_file}" if config_file else "no endpoint"))
                if unanswered:
                    raise ConnectionError(f"nothing answered at {where} within {total:g} s: is `sqkf env` (or "
                                          "`sqkf router`) running there?") from None
                raise ConnectionError(f"zenoh could not open a {mode} session ({where}): "
                                      f"{str(exc).split(' at /')[0]}") from None

    def admission(self, executor: Executor | None = None) -> Admission:
        """The admission of requests served on ``executor`` (the transport's own without one)."""
        executor = executor or self._own_executor()
        with self._lock:
            adm = self._admissions.get(id(executor))
            if adm is None:
                adm = self._admissions[id(executor)] = Admission(executor, **self._admission_options)  # type: ignore[arg-type]
        return adm

    def _own_executor(self) -> Executor:
        with self._lock:
            if self._serving is None:
                self._serving = Executor("zenoh-serve")
                self._serving.spin_in_thread()
            return self._serving

    def serve(self, key_expr: str, handler: Handler, executor: Executor | None = None) -> Handle:
        """The callback only admits the query (`Admission`); the executor runs ``handler`` and
        replies, then finalises the query so its caller sees the end at once."""
        encoding, admission = self._encoding, self.admission(executor)

        def on_query(query: zenoh.Query) -> None:
            key = str(query.key_expr)
            body = query.payload
            if body is not None and len(body) > MAX_PAYLOAD:  # refused before it is copied, let alone queued
                with query:
                    query.reply_err(encode(ErrorReply(kind=ErrorKind.BAD_REQUEST, message=(
                        f"{key}: payload is {len(body)} bytes, over the {MAX_PAYLOAD} byte limit"))), encoding=encoding)
                return
            payload = body.to_bytes() if body is not None else b""

            def serve() -> None:
                with query:
                    reply = handler(key, payload)
                    if reply.ok:
                        query.reply(key, reply.payload, encoding=encoding)
                    else:
                        query.reply_err(reply.payload, encoding=encoding)

            def refuse(reason: str) -> None:
                with query:
                    query.reply_err(_refusal(key, reason), encoding=encoding)

            admission.submit(key, len(payload), serve, refuse)

        # on a router a query's callback runs on zenoh-python's thread for the queryable, not on
        # Zenoh's own: a flood on one interface is then admitted there, and Zenoh's receive thread
        # goes on taking other clients' queries (on its thread a 2,000-query burst held another
        # client's call about 200 ms; docs/architecture.md §6). On one runtime worker that thread's
        # full queue would hold the worker the replies need, so there the callback admits in place.
        indirect = executor is None or not _one_worker()
        return self._keep(self.session.declare_queryable(key_expr, _on(on_query, indirect=indirect)))

    def request(self, key: str, payload: bytes, timeout: float) -> Reply | None:
        replies = list(self.session.get(key, payload=payload, encoding=self._encoding, timeout=timeout))
        if not replies:
            return None
        r = replies[0]
        ok = r.ok
        if ok is not None:
            return Reply(True, ok.payload.to_bytes())
        return Reply(False, r.err.payload.to_bytes())

    def request_nowait(self, key: str, payload: bytes) -> None:
        self.session.get(key, self._drop_reply, payload=payload, encoding=self._encoding, timeout=2.0)

    def _publisher(self, key: str) -> zenoh.Publisher:
        pub = self._publishers.get(key)
        if pub is None:
            with self._lock:
                pub = self._publishers.get(key)
                if pub is None:
                    pub = self.session.declare_publisher(key, encoding=self._encoding,
                                                         congestion_control=zenoh.CongestionControl.BLOCK)
                    self._publishers[key] = pub
        return pub

    def publish(self, key: str, payload: bytes) -> None:
        self._publisher(key).put(payload)

    def wait_for_subscribers(self, key: str, timeout: float) -> bool:
        """Block until some subscriber matches ``key`` or ``timeout`` s pass (a replay waits for its audience)."""
        pub = self._publisher(key)
        matched = threading.Event()
        listener = pub.declare_matching_listener(lambda status: matched.set() if status.matching else None)
        try:
            return pub.matching_status.matching or matched.wait(timeout)
        finally:
            listener.undeclare()

    def subscribe(self, key_expr: str, listener: Listener, executor: Executor | None = None) -> Handle:
        deliver = on(executor, listener)
        exact = not ("*" in key_expr or "$" in key_expr)  # a key with no wildcard is every sample's own key

        def on_sample(sample: zenoh.Sample) -> None:
            payload = sample.payload  # each attribute read is a call into Zenoh: read it once
            if len(payload) <= MAX_PAYLOAD:  # a larger one is not ours: dropped before it is copied
                deliver(key_expr if exact else str(sample.key_expr), payload.to_bytes())

        return self._keep(self.session.declare_subscriber(key_expr, _callback(on_sample, executor)))

    def declare_token(self, key: str) -> Handle:
        return self._keep(self.session.liveliness().declare_token(key))

    def watch(self, key_expr: str, on_change: PresenceListener | None = None,
              executor: Executor | None = None) -> LivelinessWatch:
        return LivelinessWatch(self.session, key_expr, on_change, executor)

    def router_locators(self, zid: str | None = None) -> list[str]:
        """Where a router-mode session listens, this one's by default (it needs ``admin=True``):
        for ``listen …:0``, and to name another process to a user."""
        for r in self.session.get(f"@/{zid or self.session.zid()}/router", timeout=2.0):
            if r.ok is not None:
                return list(json.loads(r.ok.payload.to_string()).get("locators", []))
        return []

    def token_holders(self, key: str, timeout: float = 1.0) -> list[str]:
        """The Zenoh ids that answer for a live liveliness token on ``key`` (empty: nobody holds it)."""
        return [str(r.replier_id) for r in self.session.liveliness().get(key, timeout=timeout) if r.ok is not None]

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            for adm in list(self._admissions.values()):
                adm.close()
            self.session.close()
            if self._serving is not None:
                self._serving.close()
