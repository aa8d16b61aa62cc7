"""The first version's observed mode (§3.3, docs/architecture.md §7): its world agent waits for
the vision agent's estimate of the step the camera was shown (``sim/truth``), on its own thread;
no estimate in time is a miss."""

from __future__ import annotations

import threading

from protocol.codec import DecodeError, decode
from protocol.keys import Keys
from protocol.models import VisionPose, VisionPoses
from transport.base import Transport

__all__ = ["VisionGate"]


class VisionGate:
    def __init__(self, transport: Transport, keys: Keys, name: str = "box") -> None:
        self.name = name
        self._cond = threading.Condition()
        self._latest: dict[tuple[int, int], VisionPose | None] = {}
        self.misses = 0
        self.received = 0
        self._sub = transport.subscribe(keys.vision_poses, self._on_poses)

    def _on_poses(self, key: str, payload: bytes) -> None:
        try:
            msg = decode(payload, VisionPoses)
        except DecodeError:
            return  # the monitor reports undecodable traffic; the gate only needs good estimates
        pose = next((p for p in msg.poses if p.name == self.name), None)
        with self._cond:
            self.received += 1
            self._latest[(msg.round, msg.step)] = pose
            if len(self._latest) > 64:
                self._latest.pop(next(iter(self._latest)))
            self._cond.notify_all()

    def wait(self, round_index: int, step: int, timeout: float) -> VisionPose | None:
        """The estimate for (round, step), or None if none came (or the box was not seen)."""
        with self._cond:
            got = self._cond.wait_for(lambda: (round_index, step) in self._latest, timeout)
            pose = self._latest.get((round_index, step)) if got else None
        if pose is None:
            self.misses += 1
        return pose

    def close(self) -> None:
        self._sub.close()
