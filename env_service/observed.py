"""Observed mode (docs/architecture.md §7): the env takes the box pose from the vision agent
instead of its own state. After each box response it shows the synthetic camera the simulated
truth (``sim/truth``) and holds the step's event until the vision agent's estimate of that very
step comes; the estimate becomes the box pose the robots see and the next step starts from. No
estimate within the timeout: the env keeps its own pose, counts a miss and publishes."""

from __future__ import annotations

from typing import Callable

from env_service.service import EnvService
from protocol.codec import DecodeError, Packed, decode, encode
from protocol.keys import Keys
from protocol.models import Message, VisionPose, VisionPoses
from transport.base import Transport
from transport.executor import Executor, Timer

__all__ = ["CameraSteps"]


class CameraSteps:
    """Runs on the env's executor: the estimate arrives as one more message, the timeout as a timer."""

    def __init__(self, transport: Transport, keys: Keys, service: EnvService,
                 publish: Callable[[Message | Packed], None], timeout: float, executor: Executor,
                 name: str = "box") -> None:
        self.transport, self.keys, self.service, self.publish = transport, keys, service, publish
        self.timeout, self.executor, self.name = timeout, executor, name
        self.received = 0
        self.misses = 0
        self._held: tuple[Packed, Timer] | None = None  # the step event waiting for its estimate
        self._sub = transport.subscribe(keys.vision_poses, self._on_poses, executor)

    def through_the_camera(self, event: Packed) -> None:
        """Show the camera this step's simulated truth and hold the step ``event`` until it answers."""
        truth = self.service.world_event().model_copy(update={"round": event.data["round"],
                                                              "step": event.data["step"]})
        self._held = (event, self.executor.after(self.timeout, lambda: self._release(event, None)))
        self.transport.publish(self.keys.sim_truth, encode(truth))

    def _on_poses(self, key: str, payload: bytes) -> None:
        try:
            msg = decode(payload, VisionPoses)
        except DecodeError:
            return  # the monitor reports undecodable traffic; observed mode needs good estimates only
        self.received += 1
        held = self._held
        if held is not None and (msg.round, msg.step) == (held[0].data["round"], held[0].data["step"]):
            held[1].cancel()
            self._release(held[0], next((p for p in msg.poses if p.name == self.name), None))

    def _release(self, event: Packed, seen: VisionPose | None) -> None:
        if self._held is None or self._held[0] is not event:
            return
        self._held = None
        if seen is None or not self.service.observe_box(seen.x, seen.y, seen.theta):
            self.misses += 1
        else:
            event = Packed(event.cls, {**event.data, "box": {"x": seen.x, "y": seen.y, "theta": seen.theta}})
        self.publish(event)

    def close(self) -> None:
        self._sub.close()
