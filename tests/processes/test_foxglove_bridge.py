"""`sqkf bridge foxglove` (issue #19): a live world over Foxglove's WebSocket protocol, as
Foxglove itself connects to it. The env and three robots are real processes on a real
Zenoh bus; the client here speaks the protocol (subprotocol ``foxglove.sdk.v1``: a
``serverInfo``, ``advertise`` of channels, ``subscribe``, then binary message frames)."""

from __future__ import annotations

import asyncio
import base64
import json
import re
import struct
import threading

import pytest
import websockets
from jsonschema import Draft202012Validator

from readers import scene_class

DEADLINE = 90.0


class FoxgloveClient:
    """The viewer's side: what was advertised, and the messages of its subscriptions."""

    def __init__(self, ws) -> None:
        self.ws = ws
        self.channels: dict[int, dict] = {}
        self.subscribed: dict[int, int] = {}  # subscription id -> channel id

    async def next_frame(self):
        while True:
            m = await self.ws.recv()
            if isinstance(m, bytes):
                op, sub, _t = struct.unpack_from("<BIQ", m)
                if op == 1:
                    return self.channels[self.subscribed[sub]], m[13:]
                continue
            msg = json.loads(m)
            if msg["op"] == "advertise":
                self.channels.update({c["id"]: c for c in msg["channels"]})

    async def channel(self, topic: str) -> dict:
        while not any(c["topic"] == topic for c in self.channels.values()):
            await self.next_frame_or_control()
        return next(c for c in self.channels.values() if c["topic"] == topic)

    async def next_frame_or_control(self) -> None:
        m = await self.ws.recv()
        if isinstance(m, str):
            msg = json.loads(m)
            if msg["op"] == "advertise":
                self.channels.update({c["id"]: c for c in msg["channels"]})

    async def subscribe(self, channel: dict) -> None:
        sub = len(self.subscribed) + 1
        self.subscribed[sub] = channel["id"]
        await self.ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": sub, "channelId": channel["id"]}]}))


@pytest.mark.timeout(240)
def test_a_live_round_is_seen_in_foxglove_as_json_channels_and_a_scene(local_system):
    """A viewer connects before the round (§6.3's step protocol), sees the world's channels
    advertised with their schemas, and decodes the running round's scene and step events."""
    with local_system(3, rounds=1, max_steps=60, start_robots=False,
                      observers=[["bridge", "foxglove", "--port", "0"]]) as system:
        line = next(x for x in system.observer_output(0).read_text().splitlines() if x.startswith("BRIDGING"))
        url = re.search(r"ws://\S+", line).group(0)
        world = system.keys.world
        started = threading.Event()

        async def view() -> tuple[list, list]:
            async with websockets.connect(url, subprotocols=["foxglove.sdk.v1"]) as ws:
                client = FoxgloveClient(ws)
                info = json.loads(await ws.recv())
                assert info["op"] == "serverInfo"
                scene = await client.channel(f"sqkf/{world}/scene")
                assert scene["schemaName"] == "foxglove.SceneUpdate" and scene["encoding"] == "protobuf"
                await client.subscribe(scene)
                steps_channel = await client.channel(f"sqkf/{world}/env/events/StepEvent")
                assert steps_channel["schemaEncoding"] == "jsonschema" and steps_channel["encoding"] == "json"
                await client.subscribe(steps_channel)
                threading.Thread(target=lambda: (system.start_robot_processes(), started.set()), daemon=True).start()
                scenes, steps = [], []
                while len(scenes) < 5 or len(steps) < 5:
                    channel, data = await client.next_frame()
                    (scenes if channel is scene else steps).append(data)
                return [scene, *scenes], [steps_channel, *steps]

        scenes, steps = asyncio.run(asyncio.wait_for(view(), DEADLINE))
        assert started.wait(30)
        SceneUpdate = scene_class(base64.b64decode(scenes[0]["schema"]))
        ids = {e.id for e in SceneUpdate.FromString(scenes[-1]).entities}
        assert {"arena", "goal", "box"} <= ids and any(i.startswith("obstacle/") for i in ids)
        validator = Draft202012Validator(json.loads(steps[0]["schema"]))
        events = [json.loads(d) for d in steps[1:]]
        assert all(validator.is_valid(e) for e in events)
        assert [e["step"] for e in events] == sorted(e["step"] for e in events)
        assert system.wait_robots(120) == [0, 0, 0]
        assert system.stop_observers() == [130]  # 128 + SIGINT: it finished and stopped
        assert re.search(r"bridged \d+ messages", system.observer_output(0).read_text())


def test_a_bridge_on_a_taken_port_says_so_in_one_line_at_once():
    """A port already in use ends the bridge before it waits for any env: exit 2, one line."""
    import socket
    import subprocess
    import sys

    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        done = subprocess.run([sys.executable, "-m", "sqkf", "bridge", "foxglove", "--port", str(port),
                               "--wait", "30"], capture_output=True, text=True, timeout=60)
    said = " ".join((done.stdout + done.stderr).split())
    assert done.returncode == 2 and f"cannot serve on 127.0.0.1:{port}" in said and "choose another --port" in said
    assert "waiting up to" not in said and "Traceback" not in said
