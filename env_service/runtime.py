"""The env service wired to a transport: its interface served, its World stepped by its own
world thread (`EnvLoop`), its notices (wake-ups, events) carried out by one worker thread so
request handlers never block on other services, and its presence announced."""

from __future__ import annotations

import json
import logging
import queue
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from env_service.loop import EnvLoop, env_front
from transport.vision_gate import VisionGate
from env_service.reports import StepReports
from env_service.service import EnvService, Notice, Publish, Wake
from world.kinematic import World
from protocol.codec import encode
from protocol.interfaces import ENV_INTERFACE
from protocol.keys import ENV, Keys
from protocol.models import Pose, RobotStatus, RoundEvent, StepEvent, TraceBatch
from transport.rpc import RemoteError, RobotClient, serve_interface, serve_robot_scoped
from transport.ticker import Ticker
from transport.trace import TraceBuffer
from transport.base import Transport

__all__ = ["EnvRuntime"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class _Trace:
    batch: TraceBatch


class EnvRuntime:
    """``trace`` publishes a `TraceBatch` of the calls served every ``tick`` seconds; the
    world snapshot (`WorldEvent`) goes out at every change and every ``world_every`` s."""

    def __init__(self, transport: Transport, keys: Keys, world: World, seed: int, *, trace: bool = True,
                 rpc_timeout: float = 2.0, event_log: Path | None = None, tick: float = 0.25,
                 world_every: float = 2.0, observed: bool = False, vision_timeout: float = 2.0) -> None:
        self.transport, self.keys = transport, keys
        self._log = open(event_log, "a", encoding="utf-8") if event_log is not None else None
        self._log_lock = threading.Lock()  # the world thread and the notices worker both publish
        self._notices: queue.SimpleQueue[Notice | _Trace | None] = queue.SimpleQueue()
        self.loop = EnvLoop(on_error=_report)
        self.service = EnvService(world, seed, notify=self._notify, run_world=self.loop.post,
                                  call_world=self.loop.call)
        self._robots = {i: RobotClient(transport, (lambda m, i=i: keys.robot_rpc(i, m)), timeout=rpc_timeout, retries=1)
                        for i in range(world.config.n_robots)}
        self._traces = TraceBuffer(ENV, lambda b: self._notices.put(_Trace(b))) if trace else None
        tracer = self._traces.record if self._traces else None
        front = env_front(self.service)
        self._handles = serve_interface(transport, ENV_INTERFACE, front, keys.env_rpc, trace=tracer)
        self._handles += serve_robot_scoped(transport, ENV_INTERFACE, front, keys.env_robot_rpc,
                                            range(world.config.n_robots), trace=tracer)
        # wake-ups go out in parallel: one round trip for the team, not one per robot
        self._wakers = ThreadPoolExecutor(max_workers=min(8, world.config.n_robots), thread_name_prefix="env-wake")
        self.vision = VisionGate(transport, keys) if observed else None
        self.vision_timeout = vision_timeout
        self._worker = threading.Thread(target=self._work, name="env-notices", daemon=True)
        self._worker.start()
        self._notices.put(Publish(self.service.world_event()))
        self._world_every, self._last_world = world_every, time.monotonic()
        self._ticker = Ticker(tick, self._tick, name="env-ticks")
        self._reports = StepReports(transport, keys, self.service, tracer)
        self._presence = transport.watch(keys.alive("robot", None) + "/*", self._on_presence)
        self._token = transport.declare_token(keys.alive(ENV))  # last: after the queryables (zenoh#588)

    def _on_presence(self, key: str, alive: bool) -> None:
        """A robot's liveliness token came or went (runs on a Zenoh thread): its status follows."""
        try:
            robot_id = int(key.rsplit("/", 1)[1])
        except ValueError:
            return
        if self.service.mark_presence(robot_id, alive):
            self._notices.put(Publish(RobotStatus(robot_id=robot_id, alive=alive)))

    def _tick(self) -> None:
        if self._traces is not None:
            self._traces.flush()
        if time.monotonic() - self._last_world >= self._world_every:
            self._last_world = time.monotonic()
            self._notices.put(Publish(self.service.world_event()))  # for observers that joined late

    def _through_the_camera(self, event: StepEvent) -> StepEvent:
        """Observed mode: show the camera the simulated truth of this step, take its box pose."""
        assert self.vision is not None
        truth = self.service.world_event().model_copy(update={"round": event.round, "step": event.step})
        self.transport.publish(self.keys.sim_truth, encode(truth))
        seen = self.vision.wait(event.round, event.step, self.vision_timeout)
        if seen is None or not self.service.observe_box(seen.x, seen.y, seen.theta):
            return event
        return event.model_copy(update={"box": Pose(x=seen.x, y=seen.y, theta=seen.theta)})

    def _wake(self, robot_id: int) -> None:
        try:
            self._robots[robot_id].awake_me()
        except RemoteError:
            pass  # a robot that misses a wake-up recovers by asking get_round_state

    def _notify(self, notice: Notice) -> None:
        """The world thread publishes its own events (the step's wake-up goes out with one
        thread hand-off fewer); wake-up calls and everything from other threads go to the worker."""
        if isinstance(notice, Publish) and threading.current_thread() is self.loop.thread:
            self._publish(notice)
        else:
            self._notices.put(notice)

    def _publish(self, notice: Publish) -> None:
        data = notice.event
        if isinstance(data, StepEvent) and self.vision is not None:
            data = self._through_the_camera(data)
        self.transport.publish(self.keys.env_events, encode(data))
        if isinstance(data, RoundEvent):
            log.info("round %d ended: %s after %d steps, reward sum %.2f", data.round,
                     "goal reached" if data.reached else "step cap", data.steps, data.reward_sum)
        elif isinstance(data, RobotStatus):
            log.info("robot %d %s", data.robot_id, "is up" if data.alive else "left the team")
        if self._log is not None:
            line = json.dumps({"t": time.time(), "schema": type(data).__name__, "data": data.model_dump(mode="json")})
            with self._log_lock:
                self._log.write(line + "\n")
                self._log.flush()

    def _work(self) -> None:
        while True:
            notice = self._notices.get()
            if notice is None:
                return
            if isinstance(notice, Wake):
                list(self._wakers.map(self._wake, notice.robots))
            elif isinstance(notice, Publish):
                self._publish(notice)
            else:
                self.transport.publish(self.keys.trace(ENV), encode(notice.batch))

    def close(self) -> None:
        self._ticker.close()
        self._presence.close()
        self._reports.close()
        for h in self._handles:  # no new requests; the world thread ends after the work it has
            h.close()
        self.loop.close()
        if self.vision is not None:
            self.vision.close()
        self._notices.put(None)
        self._worker.join(timeout=5)
        self._wakers.shutdown(wait=True)
        self._token.close()
        if self._log is not None:
            self._log.close()


def _report(exc: BaseException) -> None:
    """A failure on the world thread that no caller waits for (a step after its reply)."""
    log.error("the world thread's work failed", exc_info=exc)
