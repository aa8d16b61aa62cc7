"""A world's traffic into an MCAP file that Foxglove opens as it is: the wire messages as
JSON (`transport.mcap_log`) and, derived from them, the 3-D scene (`observer.scene`)."""

from __future__ import annotations

import time
from pathlib import Path

from observer.scene import SceneFeed, scene_schema
from protocol.keys import Keys
from transport.mcap_log import Recorder, SchemaRecord

__all__ = ["WorldRecorder", "scene_topic"]


def scene_topic(world: str) -> str:
    return f"{Keys(world).root}/scene"


class WorldRecorder:
    """`Recorder` plus the scene; use as a context manager (or call `close`). Not thread-safe:
    one writer thread feeds it."""

    def __init__(self, path: Path | str, world: str, chunk_size: int = 64 * 1024) -> None:
        self.recorder = Recorder(path, chunk_size=chunk_size, metadata={"world": world})
        self.topic = scene_topic(world)
        schema = scene_schema()
        self._schema = SchemaRecord(schema.name, schema.encoding, bytes(schema.data))
        self._feed = SceneFeed()
        self.scenes = 0

    @property
    def count(self) -> int:
        """Wire messages recorded (the derived scene not counted)."""
        return self.recorder.count - self.scenes

    def write(self, key: str, payload: bytes, log_time_ns: int | None = None) -> None:
        t = time.time_ns() if log_time_ns is None else log_time_ns
        message = self.recorder.write(key, payload, t)
        scene = self._feed.update(message, t) if message is not None else None
        if scene is not None:
            self.recorder.write_derived(self.topic, self._schema, "protobuf", scene.encode(), t)
            self.scenes += 1

    def close(self) -> None:
        self.recorder.close()

    def __enter__(self) -> "WorldRecorder":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
