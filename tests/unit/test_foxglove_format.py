"""Recordings that Foxglove opens without plugins (issue #19): every message is JSON that
validates against its own channel's JSON Schema, a topic carries one type, and the scene
is Foxglove's own ``foxglove.SceneUpdate``; recordings of the earlier msgpack format
still read. The material is a recorded run of the step protocol (docs/architecture.md §5)."""

from __future__ import annotations

import json
from collections import defaultdict

import pytest
from jsonschema import Draft202012Validator
from mcap.reader import make_reader
from mcap.writer import Writer

from protocol.codec import decode, encode, peek_schema
from transport.mcap_log import read_log, read_metadata
from protocol.models import Point, Pose, RobotStatus, StepEvent, WorldEvent
from observer.world_recorder import scene_topic

from readers import scene_class
from recorded import WORLD


@pytest.fixture
def recording(recorded_run):
    """The worker's one recorded run (tests/conftest.py): its file and what was published."""
    return recorded_run


def _iter(path):
    with open(path, "rb") as f:
        yield from make_reader(f).iter_messages()


def test_every_message_validates_against_its_own_channels_schema(recording):
    """Each JSON message matches its channel's jsonschema exactly (every field, no other)."""
    path, seen = recording
    validators: dict[int, Draft202012Validator] = {}
    checked = 0
    for schema, channel, message in _iter(path):
        if channel.message_encoding != "json":
            continue
        assert schema is not None and schema.encoding == "jsonschema"
        if schema.id not in validators:
            validators[schema.id] = Draft202012Validator(json.loads(schema.data))
        errors = list(validators[schema.id].iter_errors(json.loads(message.data)))
        assert not errors, f"{channel.topic}: {errors[0].message}"
        checked += 1
    assert checked == len(seen)  # every wire message of a clean run is JSON


def test_a_schema_refuses_a_message_with_an_extra_or_missing_field(recording):
    """The schema is exact, not permissive: it describes the message and nothing else."""
    path, _ = recording
    schema, _, message = next((s, c, m) for s, c, m in _iter(path) if s is not None and s.name == "sqkf.StepEvent")
    v = Draft202012Validator(json.loads(schema.data))
    fields = json.loads(message.data)
    assert v.is_valid(fields)
    assert not v.is_valid({**fields, "schema": "StepEvent"})
    assert not v.is_valid({k: x for k, x in fields.items() if k != "reward"})
    assert not v.is_valid({**fields, "box": {**fields["box"], "z": 1.0}})  # nested models are exact too


def test_a_topic_carries_one_type(recording):
    """The env's event key carries four types; each is its own topic ``<key>/<Model>``."""
    path, _ = recording
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    by_topic: dict[str, set[int]] = defaultdict(set)
    for c in summary.channels.values():
        by_topic[c.topic].add(c.schema_id)
    assert all(len(ids) == 1 for ids in by_topic.values())
    events = f"sqkf/{WORLD}/env/events"
    assert {f"{events}/StepEvent", f"{events}/WorldEvent", f"{events}/RoundEvent"} <= by_topic.keys()
    assert all(c.metadata["key"] == events for c in summary.channels.values() if c.topic.startswith(events + "/"))


def test_the_scene_is_foxglove_scene_update_with_box_goal_obstacles_and_trail(recording):
    """Each step's scene parses with the protobuf schema in the file; the box stands where the
    step left it (1 world unit = 1 cm), the trail ends there, obstacles are as the snapshot."""
    path, seen = recording
    scenes = [(s, m) for s, c, m in _iter(path) if c.topic == scene_topic(WORLD)]
    assert scenes and all(s.name == "foxglove.SceneUpdate" and s.encoding == "protobuf" for s, _ in scenes)
    SceneUpdate = scene_class(scenes[0][0].data)
    last_scene = SceneUpdate.FromString(scenes[-1][1].data)
    steps = [decode(p, StepEvent) for _, p in seen if peek_schema(p)[0] == "StepEvent"]
    worlds = [decode(p, WorldEvent) for _, p in seen if peek_schema(p)[0] == "WorldEvent"]
    entities = {e.id: e for e in last_scene.entities}
    last_step, world = steps[-1], [w for w in worlds if w.round == steps[-1].round][-1]
    if worlds[-1].round > last_step.round:  # the env drew the next round after the last step
        last_step, world = None, worlds[-1]
    box = (last_step or world).box
    cube = entities["box"].cubes[0]
    assert cube.pose.position.x == pytest.approx(box.x / 100) and cube.pose.position.y == pytest.approx(box.y / 100)
    assert cube.size.x == pytest.approx(world.box_length / 100)
    assert {i for i in entities if i.startswith("obstacle/")} == {f"obstacle/{i}" for i in range(len(world.obstacles))}
    assert entities["goal"].cylinders[0].pose.position.x == pytest.approx(world.goal.x / 100)
    with_trail = [{e.id: e for e in SceneUpdate.FromString(m.data).entities} for _, m in scenes]
    longest = max((e for e in with_trail if "trail" in e), key=lambda e: len(e["trail"].lines[0].points))
    trail, mid_box = longest["trail"].lines[0].points, longest["box"].cubes[0].pose.position
    assert len(trail) > 10
    assert (trail[-1].x, trail[-1].y) == pytest.approx((mid_box.x, mid_box.y))
    assert trail[-1].z > cube.size.z  # above the box, so it stays visible
    assert last_scene.deletions[0].type == 1  # ALL: each scene is whole


def test_the_recording_names_its_world_and_format(recording):
    """The metadata a monitor or Foxglove shows: which world, which format."""
    path, _ = recording
    assert read_metadata(path) == {"world": WORLD, "format": "2"}


def test_a_recording_of_the_earlier_msgpack_format_still_reads(tmp_path):
    """Format 1 stored msgpack envelopes on ``msgpack`` channels named by key; `read_log`
    yields them as they were."""
    path = tmp_path / "old.mcap"
    events = [encode(RobotStatus(robot_id=1, alive=True)),
              encode(StepEvent(round=0, step=0, actions=(1, 2), reward=0.5, r_distance=0.4, r_rotation=0.1,
                               r_obstacle=0.0, box=Pose(x=1, y=2), goal=Point(x=3, y=4), moved=True, reached=False,
                               done=False)),
              b"\xc1 not msgpack"]
    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="sqkf", library="sqkf")
        sid = w.register_schema(name="StepEvent", encoding="jsonschema", data=b"{}")
        ch = w.register_channel(topic=f"sqkf/{WORLD}/env/events", message_encoding="msgpack", schema_id=sid)
        raw = w.register_channel(topic=f"sqkf/{WORLD}/env/events", message_encoding="msgpack", schema_id=0)
        for i, p in enumerate(events):
            w.add_message(raw if i == 2 else ch, log_time=i, data=p, publish_time=i)
        w.finish()
    assert [m.payload for m in read_log(path)] == events
    assert {m.key for m in read_log(path)} == {f"sqkf/{WORLD}/env/events"}


def test_scenes_come_at_most_ten_a_second_and_the_trail_stays_bounded():
    """A world stepping 1,000 times a second for 5 s (a fast trained team, §6.3): 50 scenes
    and the round's end, not 5,000; the trail thinned to at most 400 points, still ending at the box."""
    from observer.scene import SceneFeed

    feed = SceneFeed()
    world = WorldEvent(round=0, step=0, world_version=1, width=950, height=700, box_length=120, box_width=80,
                       detection_radius=200, box=Pose(x=100, y=100), goal=Point(x=800, y=600), goal_tolerance=40,
                       obstacles=())
    scenes = [feed.update(world, 0)]
    for k in range(5000):
        x, y = 100 + 0.14 * k, 100 + 0.1 * k
        scenes.append(feed.update(StepEvent(round=0, step=k, actions=(0, 1, 2), reward=0.1, r_distance=0.1,
                                            r_rotation=0.0, r_obstacle=0.0, box=Pose(x=x, y=y), goal=Point(x=800, y=600),
                                            moved=True, reached=k == 4999, done=k == 4999), (k + 1) * 1_000_000))
    made = [s for s in scenes if s is not None]
    assert 50 <= len(made) <= 53
    assert made[-1] is scenes[-1]  # the round's end is always drawn
    assert len(feed.trail) <= 400
    assert feed.trail[0] == (100.0, 100.0)
