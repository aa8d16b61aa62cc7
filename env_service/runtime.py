"""The env service wired to a transport, on one executor (docs/architecture.md §6): its
interface served from one queryable, the robots' step reports and presence, the periodic
traces and world snapshots, and what the service asks for after a change (events published,
robots woken) all run on the env's executor, one at a time. A world whose step takes long
(the pymunk world) steps on a thread of its own and hands each result back."""

from __future__ import annotations

import logging
import math
import secrets
import time
from pathlib import Path
from typing import Callable, TypeVar

from env_service.event_log import EventLog, resume_point
from env_service.observed import CameraSteps
from env_service.reports import StepReports
from env_service.service import EnvService, Notice, RejoinAt, StepWorld, Wake, step_here
from protocol.codec import Packed, encode, pack
from protocol.interfaces import ENV_INTERFACE
from protocol.keys import ENV, Keys
from protocol.models import EMPTY, Message, RobotStatus, RoundEvent
from transport.base import Transport
from transport.executor import Executor
from transport.rpc import serve_interface
from transport.trace import TraceBuffer
from world.kinematic import World

__all__ = ["EnvRuntime"]

log = logging.getLogger(__name__)

T = TypeVar("T")
_AWAKE = encode(EMPTY)


class _WorldThread:
    """Steps a slow world on a thread of its own; each result goes back to the owner's executor."""

    def __init__(self, executor: Executor) -> None:
        self._executor = executor
        self._work = Executor("env-world")
        self.thread = self._work.spin_in_thread()

    def __call__(self, work: Callable[[], T], then: Callable[[T], None]) -> None:
        self._work.post(lambda: self._executor.post(then, work()))

    def close(self) -> None:
        self._work.close()


class _Paced:
    """At most one team step every ``period`` s: a step's result is handed on (its events published,
    the team woken) no sooner than ``period`` after the last was. A lab's pace: a simulation that
    steps as often as real pushes could, or slowly enough for people watching to follow."""

    def __init__(self, executor: Executor, period: float, step_world: StepWorld) -> None:
        self._executor, self.period, self._step_world = executor, period, step_world
        self._last = -math.inf

    def __call__(self, work: Callable[[], T], then: Callable[[T], None]) -> None:
        def hand_on(result: T) -> None:
            wait = self._last + self.period - time.monotonic()
            if wait > 0:
                self._executor.after(wait, lambda: self._hand(then, result))
            else:
                self._hand(then, result)

        self._step_world(work, hand_on)

    def _hand(self, then: Callable[[T], None], result: T) -> None:
        self._last = time.monotonic()
        then(result)


class EnvRuntime:
    """``trace`` publishes a `TraceBatch` of the calls served every ``tick`` seconds; the world
    snapshot (`WorldEvent`) goes out at every change and every ``world_every`` s. Given no
    ``executor``, the runtime spins one on a thread of its own (a harness in one process). ``pace``
    caps the team's steps a second (`_Paced`; None: as fast as the team goes). With an
    ``event_log`` that holds rounds already, the env goes on after them (`env_service.event_log`)."""

    def __init__(self, transport: Transport, keys: Keys, world: World, seed: int, *, trace: bool = True,
                 rpc_timeout: float = 2.0, event_log: Path | None = None, tick: float = 0.25,
                 world_every: float = 2.0, observed: bool = False, vision_timeout: float = 2.0,
                 executor: Executor | None = None, pace: float | None = None, rejoin_at: RejoinAt = "round"
                 ) -> None:
        self.transport, self.keys = transport, keys
        self.executor = executor or Executor("env", where_it_lands=True)
        self.env_run = secrets.token_hex(4)  # an identity, not a draw: no seed wanted
        resume = resume_point(event_log) if event_log is not None else None
        self._log = EventLog(event_log, self.env_run) if event_log is not None else None
        step_world: StepWorld = step_here if world.step_is_quick else _WorldThread(self.executor)
        self.world_thread = step_world if isinstance(step_world, _WorldThread) else None
        if pace is not None:
            step_world = _Paced(self.executor, 1.0 / pace, step_world)
        self.service = EnvService(world, seed, notify=self._notify, step_world=step_world, rejoin_at=rejoin_at,
                                  first_round=resume.first_round if resume else 0,
                                  held=resume.held if resume else (), env_run=self.env_run)
        if resume is not None and resume.first_round:
            log.info("env run %s goes on from round %d: its event log %s holds rounds up to %d", self.env_run,
                     resume.first_round, event_log, resume.first_round - 1)
        self._robot_keys = [keys.robot_rpc(i, "awake_me") for i in range(world.config.n_robots)]
        self._traces = TraceBuffer(ENV, lambda b: transport.publish(keys.trace(ENV), encode(b))) if trace else None
        tracer = self._traces.record if self._traces else None
        ex = self.executor
        self._handles = [serve_interface(transport, ENV_INTERFACE, self.service, keys.env_rpc, trace=tracer,
                                         robots=range(world.config.n_robots), executor=ex)]
        self.camera = CameraSteps(transport, keys, self.service, self._publish, vision_timeout, ex) if observed else None
        self._reports = StepReports(transport, keys, self.service, tracer, ex)
        self._presence = transport.watch(keys.alive("robot", None) + "/*", self._on_presence, ex)
        self._timers = [ex.every(world_every, lambda: self._publish(self.service.world_event()))]
        if self._traces is not None:
            self._timers.append(ex.every(tick, self._traces.flush))
        self._publish(self.service.world_event())
        self._token = transport.declare_token(keys.alive(ENV))  # last: after the queryable (zenoh#588)
        self._spinner = None if executor is not None else ex.spin_in_thread()

    def _on_presence(self, key: str, alive: bool) -> None:
        """A robot's liveliness token came or went: its status follows."""
        try:
            robot_id = int(key.rsplit("/", 1)[1])
        except ValueError:
            return
        if self.service.mark_presence(robot_id, alive):
            self._publish(RobotStatus(robot_id=robot_id, alive=alive))

    def _notify(self, notice: Notice) -> None:
        if isinstance(notice, Wake):
            for robot_id in notice.robots:  # a robot that misses a wake-up asks get_round_state later
                self.transport.request_nowait(self._robot_keys[robot_id], _AWAKE)
        elif isinstance(notice.event, Packed) and self.camera is not None:
            self.camera.through_the_camera(notice.event)  # it publishes the event once the camera saw the step
        else:
            self._publish(notice.event)

    def _publish(self, data: Message | Packed) -> None:
        """Logged first, then published: what any robot may learn from is in the log (`EventLog`)."""
        if isinstance(data, Packed):
            if self._log is not None:
                self._log.write(data.cls.__name__, data.data)
            self.transport.publish(self.keys.env_events, pack(data.cls, data.data))
            return
        if self._log is not None:
            self._log.write(type(data).__name__, data.model_dump(mode="json"))
        self.transport.publish(self.keys.env_events, encode(data))
        if isinstance(data, RoundEvent):
            log.info("round %d ended: %s after %d steps, reward sum %.2f", data.round,
                     "goal reached" if data.reached else "step cap", data.steps, data.reward_sum)
        elif isinstance(data, RobotStatus):
            log.info("robot %d %s", data.robot_id, "is up" if data.alive else "left the team")

    def spin(self) -> None:
        """Serve on this thread until the executor is stopped (the env process's main thread)."""
        self.executor.spin()

    def close(self) -> None:
        def last() -> None:
            for timer in self._timers:
                timer.cancel()
            if self._traces is not None:
                self._traces.flush()

        self.executor.call(last)
        self._presence.close()
        self._reports.close()
        for h in self._handles:  # no new requests
            h.close()
        if self.camera is not None:
            self.camera.close()
        if self.world_thread is not None:
            self.world_thread.close()
        self.executor.close()
        self._token.close()
        if self._log is not None:
            self._log.close()
