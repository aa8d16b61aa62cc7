"""``sqkf bridge foxglove``: a live world in Foxglove (or Lichtblick). It serves Foxglove's
WebSocket protocol through the Foxglove SDK and republishes a world's traffic as the
channels a recording has (`transport.mcap_log`, format 2): each wire message as JSON on
``<key>/<Model>`` with its exact JSON Schema, and the 3-D scene (``foxglove.SceneUpdate``)
on ``sqkf/<world>/scene``. Open Foxglove, *Open connection*, *Foxglove WebSocket*,
``ws://HOST:PORT``.

Zenoh callbacks only queue what arrives; one worker decodes and logs, so a slow viewer
never holds up the bus (the SDK drops a slow client's oldest messages). The env's event
channels are advertised from the start (a layout finds its topics before the first round);
the others as their first message arrives.
"""

from __future__ import annotations

import queue
import threading
import time

import foxglove
from foxglove.channels import SceneUpdateChannel

from observer.scene import SceneFeed
from observer.world_recorder import scene_topic
from protocol.codec import DecodeError, decode_any
from protocol.json_schema import json_channel, to_json
from protocol.keys import Keys
from protocol.models import RobotStatus, RoundEvent, StepEvent, WorldEvent
from transport.base import Transport

__all__ = ["FoxgloveBridge"]


class FoxgloveBridge:
    """Serves ``world`` on ``ws://host:port`` (port 0: any free one, see `port`) until `close`."""

    def __init__(self, transport: Transport, world: str, host: str = "127.0.0.1", port: int = 8765) -> None:
        self.keys, self.host = Keys(world), host
        self.context = foxglove.Context()
        self.server = foxglove.start_server(name=f"sqkf {world}", host=host, port=port, context=self.context)
        self._channels: dict[tuple[str, str], foxglove.Channel] = {}
        self._scene = SceneUpdateChannel(scene_topic(world), context=self.context)
        self._feed = SceneFeed()
        for cls in (WorldEvent, StepEvent, RoundEvent, RobotStatus):  # there from the start, for layouts
            self._channel(self.keys.env_events, cls)
        self.forwarded = 0
        self.undecodable = 0
        self._inbox: queue.SimpleQueue[tuple[str, bytes, int] | None] = queue.SimpleQueue()
        self._worker = threading.Thread(target=self._run, name="foxglove-bridge", daemon=True)
        self._worker.start()
        self._sub = transport.subscribe(self.keys.everything, lambda k, p: self._inbox.put((k, p, time.time_ns())))

    @property
    def port(self) -> int:
        return self.server.port

    @property
    def url(self) -> str:
        return f"ws://{self.host}:{self.port}"

    def _channel(self, key: str, cls: type) -> foxglove.Channel:
        ch = self._channels.get((key, cls.__name__))
        if ch is None:
            spec = json_channel(key, cls)
            ch = self._channels[(key, cls.__name__)] = foxglove.Channel(
                spec.topic, schema=foxglove.Schema(name=spec.schema_name, encoding="jsonschema", data=spec.schema),
                message_encoding="json", context=self.context, metadata=spec.metadata)
        return ch

    def _run(self) -> None:
        while (item := self._inbox.get()) is not None:
            key, payload, t = item
            try:
                message = decode_any(payload)
            except DecodeError:
                self.undecodable += 1  # a viewer has no use for it; the monitor shows it
                continue
            self._channel(key, type(message)).log(to_json(message), log_time=t)
            scene = self._feed.update(message, t)
            if scene is not None:
                self._scene.log(scene, log_time=t)
            self.forwarded += 1

    def close(self) -> None:
        self._sub.close()
        self._inbox.put(None)
        self._worker.join(10)
        self.server.stop()
