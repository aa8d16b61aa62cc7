"""The vision agent on the bus: it turns frames into `VisionPoses` on ``vision/poses``.

`SyntheticVision` renders the simulated truth the env shows it (``sim/truth``, observed
mode), with the robots where their `RobotState` says, or a recorded world (`replay`),
with the robots where each recorded step put them, through the synthetic camera, and
answers each step with the estimate of that step. `CameraVision` reads a real source."""

from __future__ import annotations

import math
import queue
import threading
import time
from typing import Iterable, Sequence

import numpy as np

from protocol.actions import contact_point_world, push_direction_world
from protocol.codec import DecodeError, decode, encode
from protocol.keys import Keys
from protocol.models import RobotState, StepEvent, VisionPose, VisionPoses, WorldEvent
from transport.mcap_log import LoggedMessage
from transport.base import Transport
from vision_service.camera import FloorCamera
from vision_service.markers import MarkedObject, PoseEstimate, reconstruct
from vision_service.sources import FrameSource
from vision_service.synthetic import BOX_BODY, ROBOT_BODY, Camera, SceneObject
from vision_service.tracker import Tracker

__all__ = ["SyntheticVision", "CameraVision", "poses_message"]


def poses_message(estimates: Sequence[PoseEstimate], frame: int, round_index: int = -1,
                  step: int = -1, stamp: float | None = None) -> VisionPoses:
    """``stamp``: when the frame was taken (default: now); a robot fusing its pose compares
    the estimate with where it was then (`pioneer.fusion`)."""
    return VisionPoses(stamp=time.time() if stamp is None else stamp, frame=frame, round=round_index, step=step,
                       poses=tuple(VisionPose(name=p.name, x=p.x, y=p.y, theta=p.theta,
                                              confidence=min(1.0, max(0.0, p.confidence))) for p in estimates))


class SyntheticVision:
    def __init__(self, transport: Transport, keys: Keys, camera: Camera, tracker: Tracker,
                 layout: Sequence[MarkedObject], rng: np.random.Generator) -> None:
        self.transport, self.keys, self.camera, self.tracker = transport, keys, camera, tracker
        self.layout, self.rng = list(layout), rng
        self.frames = 0
        self._robots: dict[int, RobotState] = {}
        # each frame to draw: the truth, and the robots' poses if the frame fixes them (a replay)
        self._inbox: queue.SimpleQueue[tuple[WorldEvent, dict[int, tuple[float, float, float]] | None] | None] = \
            queue.SimpleQueue()
        self._subs = [transport.subscribe(keys.sim_truth, self._on_truth),
                      transport.subscribe(keys.robot_state("*"), self._on_robot)]
        self._worker = threading.Thread(target=self._work, name="vision", daemon=True)
        self._worker.start()

    def _on_truth(self, key: str, payload: bytes) -> None:
        try:
            self._inbox.put((decode(payload, WorldEvent), None))
        except DecodeError:
            pass

    def _on_robot(self, key: str, payload: bytes) -> None:
        try:
            st = decode(payload, RobotState)
        except DecodeError:
            return
        self._robots[st.robot_id] = st

    def replay(self, messages: Iterable[LoggedMessage]) -> int:
        """Draw a recorded world: each recorded step's box, with the obstacles of the latest
        world snapshot and each robot at the contact point of its push of that step, facing
        along it (Fig 3.16). The robots' own states arrive a few times a second, so they lag
        a fast recording; the step's joint action does not."""
        world: WorldEvent | None = None
        last: StepEvent | None = None
        shown = 0
        for m in messages:
            if m.schema == "WorldEvent":
                world = decode(m.payload, WorldEvent)
            elif m.schema == "StepEvent" and world is not None:
                step = decode(m.payload, StepEvent)
                robots: dict[int, tuple[float, float, float]] = {}
                at = _box_before(step, last, world)
                if at is not None:
                    robots = {i: _standing(at, a) for i, a in enumerate(step.actions) if a >= 0}
                self._inbox.put((world.model_copy(update={"round": step.round, "step": step.step, "box": step.box}),
                                 robots))
                last = step
                shown += 1
        return shown

    def scene(self, truth: WorldEvent, robots: dict[int, tuple[float, float, float]] | None = None
              ) -> list[SceneObject]:
        """The box at ``truth``'s pose and the robots at ``robots`` (else where their states say)."""
        if robots is None:
            robots = {i: (st.pose.x, st.pose.y, st.pose.theta) for i, st in dict(self._robots).items()
                      if st.last_action >= 0}
        objs = []
        for m in self.layout:
            if m.name == "box":
                objs.append(SceneObject(m, (truth.box.x, truth.box.y, truth.box.theta), BOX_BODY))
            elif (pose := robots.get(int(m.name.split("/")[1]))) is not None:
                objs.append(SceneObject(m, pose, ROBOT_BODY))
        return objs

    def _work(self) -> None:
        while (item := self._inbox.get()) is not None:
            truth, robots = item
            frame = self.camera.render(self.scene(truth, robots), [(o.x, o.y, o.radius) for o in truth.obstacles],
                                       self.rng)
            estimates = reconstruct(self.tracker.detect(frame), self.layout, self.camera.floor)
            self.transport.publish(self.keys.vision_poses, encode(poses_message(estimates, self.frames, truth.round,
                                                                                truth.step)))
            self.frames += 1

    def close(self) -> None:
        """Stop listening; every frame already queued is still processed and published."""
        for s in self._subs:
            s.close()
        self._inbox.put(None)
        self._worker.join(timeout=60)


def _box_before(step: StepEvent, last: StepEvent | None, world: WorldEvent) -> tuple[float, float, float] | None:
    """Where the box stood when ``step``'s pushes met it: after the previous step of the round,
    or in a world snapshot taken just before this step; None if the recording does not say."""
    if last is not None and last.round == step.round and last.step == step.step - 1:
        return last.box.x, last.box.y, last.box.theta
    if world.round == step.round and world.step == step.step:
        return world.box.x, world.box.y, world.box.theta
    return None


def _standing(box: tuple[float, float, float], action: int) -> tuple[float, float, float]:
    """A robot's pose for push ``action`` in the kinematic world: at its contact point, facing the push."""
    x, y = contact_point_world(box, action)
    dx, dy = push_direction_world(box, action)
    return x, y, math.atan2(dy, dx)


class CameraVision:
    """A real camera (or a video, a stream, a folder of images): every frame's poses, stamped."""

    def __init__(self, transport: Transport, keys: Keys, source: FrameSource, tracker: Tracker,
                 layout: Sequence[MarkedObject], floor: FloorCamera) -> None:
        self.transport, self.keys, self.source = transport, keys, source
        self.tracker, self.layout, self.floor = tracker, list(layout), floor
        self.frames = 0

    def run(self, stop: threading.Event) -> int:
        for frame in self.source.frames():
            taken = time.time()  # as the frame arrives: processing must not age it
            if stop.is_set():
                break
            estimates = reconstruct(self.tracker.detect(frame), self.layout, self.floor)
            self.transport.publish(self.keys.vision_poses, encode(poses_message(estimates, self.frames,
                                                                                stamp=taken)))
            self.frames += 1
        return self.frames
