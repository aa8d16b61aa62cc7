"""A hardware robot's own marker, as the vision agent sees it, fed to its body (issue #20):
the overhead camera's estimates on ``vision/poses`` (docs/architecture.md §5) correct the Pioneer's
odometry (`pioneer.fusion`). A body that cannot use them (the sim body) is
not subscribed at all."""

from __future__ import annotations

from protocol.codec import DecodeError, decode
from protocol.keys import Keys
from protocol.models import VisionPoses
from transport.base import Handle, Transport

__all__ = ["follow_camera"]


def follow_camera(transport: Transport, keys: Keys, robot_id: int, body: object) -> Handle | None:
    """Subscribe ``body.camera_fix`` to this robot's estimates; None if the body takes none."""
    camera_fix = getattr(body, "camera_fix", None)
    if camera_fix is None:
        return None
    name = f"robot/{robot_id}"

    def on_poses(key: str, payload: bytes) -> None:
        try:
            poses = decode(payload, VisionPoses)
        except DecodeError:
            return  # the monitor shows bad traffic; a robot only ignores it
        for p in poses.poses:
            if p.name == name:
                camera_fix((p.x, p.y, p.theta), poses.stamp, p.confidence)

    return transport.subscribe(keys.vision_poses, on_poses)
