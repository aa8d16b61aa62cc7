"""The traffic monitor, recorder, replay and renderer (issue #4), on a recording of a real
run of the step protocol (docs/architecture.md §5: env and robots as agents exchanging the protocol's
messages), made once per session over the in-process transport (tests/recorded.py)."""

from __future__ import annotations

import math
import re

import cv2
import numpy as np
import pytest
from PIL import Image

from protocol.codec import decode, encode, peek_schema
from protocol.models import ActionList, Point, Pose, RobotState, RobotStatus, RoundEvent, StepEvent, StepReport, WorldEvent
from observer.live import view_of_recording
from transport.mcap_log import read_log, replay
from observer.render import frames_of, round_from_log, write_round
from world.drawing import COLOURS, draw_frame, layout, outcome
from observer.screen import screen, sparkline, world_map
from observer.traffic import TrafficStats
from observer.world_view import WorldView

from readers import rendered_text
from recorded import WORLD


@pytest.fixture
def recording(recorded_run):
    """The worker's one recorded run (tests/conftest.py): its file and what was published."""
    return recorded_run


def _cells(text: str, needle: str) -> list[str]:
    """The cells of the first table row containing ``needle``."""
    line = next(line for line in text.splitlines() if needle in line)
    return [c.strip() for c in line.split("│")[1:-1]]


def test_recording_keeps_every_payload_byte_for_byte_with_its_schema(recording):
    """Issue #4 item 2: all traffic of a world, messages with their schema."""
    path, seen = recording
    logged = list(read_log(path))
    assert [(m.key, m.payload) for m in logged] == seen
    assert all(m.schema == peek_schema(m.payload)[0] for m in logged)
    assert {"StepEvent", "RoundEvent", "WorldEvent", "RobotState", "TraceBatch"} <= {m.schema for m in logged}


def test_recording_is_a_standard_mcap_file_with_json_schemas(recording):
    """The file opens with the MCAP reader's summary: channels named by key and type,
    jsonschema schemas, JSON messages (issue #19: what Foxglove reads)."""
    from mcap.reader import make_reader

    path, _ = recording
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    schemas = {s.name: s for s in summary.schemas.values()}
    assert schemas["sqkf.StepEvent"].encoding == "jsonschema"
    assert b'"reward"' in schemas["sqkf.StepEvent"].data
    topics = {c.topic for c in summary.channels.values()}
    assert f"sqkf/{WORLD}/env/events/StepEvent" in topics and f"sqkf/{WORLD}/robot/0/state/RobotState" in topics
    assert {c.message_encoding for c in summary.channels.values()} == {"json", "protobuf"}


def test_monitor_screen_from_a_replayed_recording_shows_world_robots_reward_and_calls(recording):
    """Issue #4 item 1, rendered into a recording console: the box and its distance to the
    goal, the robots, the reward and the RPC table of the barrier (§6.3: each robot sets
    its action and readiness once per step, one `StepReport` since issue #17; a robot leaves
    the team after its last round, since issue #18)."""
    path, seen = recording
    text = rendered_text(screen(view_of_recording(path, WORLD), width=140))
    steps = [decode(p, StepEvent) for k, p in seen if peek_schema(p)[0] == "StepEvent"]
    worlds = [decode(p, WorldEvent) for k, p in seen if peek_schema(p)[0] == "WorldEvent"]
    last, goal = steps[-1], worlds[-1].goal
    if worlds[-1].round > last.round:  # the env already drew the next round's layout
        box = worlds[-1].box
        assert f"round / step {worlds[-1].round} / –" in text
    else:
        box = last.box
    assert f"{box.x:.1f}, {box.y:.1f}, " in text
    assert f"{math.hypot(box.x - goal.x, box.y - goal.y):.1f}" in text
    for rid in range(3):
        assert f"│  {rid} │" in text
    rounds = len({s.round for s in steps})
    assert _cells(text, "report_step")[-1] == str(3 * len(steps))  # each robot, each step
    # each round's acknowledgement, but for the last: there each robot leaves the team instead (§2.8)
    assert _cells(text, "set_robot_ready")[-1] == str(3 * (rounds - 1))
    assert _cells(text, "set_robot_status")[-1] == "3"
    assert _cells(text, "env/events")[4] == str(sum(1 for k, _ in seen if k.endswith("/env/events")))
    assert "robot/1/state" in text and "trace/env" in text
    assert "undecodable" not in text


def test_a_malformed_message_shows_as_an_error_row_not_a_crash():
    """Issue #4: undecodable traffic is reported, and the view keeps working."""
    view = WorldView(WORLD)
    view.ingest(f"sqkf/{WORLD}/env/events", b"\xc1 not msgpack", 10.0)
    view.ingest(f"sqkf/{WORLD}/robot/0/state", encode(RobotState(robot_id=0, alive=True, sleeping=False,
                                                                  pose=Pose(x=1, y=2))), 10.5)
    text = rendered_text(screen(view))
    assert "undecodable messages (1)" in text and "payload is not msgpack" in text
    assert "│  0 │" in text  # the good message after it was taken
    assert view.traffic.keys[f"sqkf/{WORLD}/env/events"].errors == 1


def test_traffic_rate_is_the_messages_of_the_last_window_over_its_length():
    """ros2-topic-hz-like: 10 Hz for 10 s reads 10 msgs/s and 10×size B/s; a silent key decays."""
    stats = TrafficStats(window=5.0)
    for i in range(100):
        stats.add("k", 50, i * 0.1)
    row = stats.rows(9.95)[0]
    assert row.rate == pytest.approx(10.0, rel=0.03) and row.bandwidth == pytest.approx(500.0, rel=0.03)
    assert row.count == 100 and row.age == pytest.approx(0.05)
    assert stats.rows(30.0)[0].rate == 0.0


def test_sparkline_scales_between_min_and_max():
    assert sparkline([0.0, 1.0, 0.5]) == "▁█▅"
    assert sparkline([]) == ""


def test_world_map_marks_goal_box_obstacles_and_robots(recording):
    path, _ = recording
    view = view_of_recording(path, WORLD)
    lines = world_map(view, 60, 20)
    body = "".join(lines[1:-1])
    assert len(lines) == 22 and all(len(line) == 62 for line in lines)
    assert "G" in body and "#" in body and "o" in body


def test_replay_keeps_the_recorded_spacing_divided_by_the_speed(recording):
    """`sqkf replay --speed X`: message i goes out (t_i − t_0) / X after the first."""
    path, _ = recording
    messages = list(read_log(path))[:50]
    clock = [0.0]
    sent: list[tuple[float, str]] = []

    def sleep(dt: float) -> None:
        clock[0] += dt

    replay(iter(messages), lambda k, p: sent.append((clock[0], k)), speed=4.0, sleep=sleep, clock=lambda: clock[0])
    expected = [(m.log_time_ns - messages[0].log_time_ns) / 1e9 / 4.0 for m in messages]
    np.testing.assert_allclose([t for t, _ in sent], expected, atol=1e-9)
    assert [k for _, k in sent] == [m.key for m in messages]


def test_render_writes_png_gif_and_mp4_of_a_recorded_round(recording, tmp_path):
    """Issue #4 item 3: the round drawn; the goal and the final box are where the events say."""
    path, _ = recording
    rec = round_from_log(read_log(path), 0)
    assert [s.step for s in rec.steps] == list(range(len(rec.steps)))
    png = write_round(rec, tmp_path / "round.png", max_side=720)
    img = cv2.imread(str(png))
    scale = 720 / max(rec.world.width, rec.world.height)
    lay = layout(rec.world, 720)
    assert lay.scale == pytest.approx(scale) and img.shape[:2] == (lay.height, lay.width)
    assert lay.width > 720 and lay.height > round(rec.world.height * scale)  # room for the axes and the legend
    end = rec.steps[-1].box
    bx, by = lay.left + int(end.x * scale), lay.top + int(round(rec.world.height * scale) - end.y * scale)
    assert tuple(img[by + 3, bx + 3]) == (40, 140, 240) or tuple(img[by - 3, bx - 3]) == (40, 140, 240)  # box fill
    gif = write_round(rec, tmp_path / "round.gif", fps=10, max_frames=40)
    with Image.open(gif) as im:
        assert im.n_frames >= 40  # the frames plus a second held at the end
    mp4 = write_round(rec, tmp_path / "round.mp4", fps=10, max_frames=40)
    cap = cv2.VideoCapture(str(mp4))
    frames = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
    cap.release()
    assert frames >= 40
    assert not list(tmp_path.glob("*.part*"))


def test_render_refuses_an_unknown_round_or_format_and_writes_nothing(recording, tmp_path):
    path, _ = recording
    with pytest.raises(ValueError, match="round 99 is not in the recording"):
        round_from_log(read_log(path), 99)
    rec = round_from_log(read_log(path), 0)
    with pytest.raises(ValueError, match="must end in one of"):
        write_round(rec, tmp_path / "round.bmp")
    assert list(tmp_path.iterdir()) == []


def test_the_outcome_gives_the_rounds_total_and_average_reward_not_the_last_steps(recording):
    """Issue #19: reached or not, the steps, and eq 3.15's reward summed over the round."""
    path, seen = recording
    rec = round_from_log(read_log(path), 0)
    rounds = [decode(p, RoundEvent) for _, p in seen if peek_schema(p)[0] == "RoundEvent"]
    ended = next(r for r in rounds if r.round == 0)
    lines = outcome(rec)
    assert lines[0] == "round 0"
    assert lines[1] == (f"goal reached in {ended.steps} steps" if ended.reached else f"not reached: {ended.steps} steps")
    assert lines[2] == f"total reward {ended.reward_sum:+.2f}"
    assert lines[3] == f"average {ended.reward_sum / ended.steps:+.3f} / step"
    assert outcome(rec, 10)[1] == f"step 10 of {len(rec.steps)}"


def test_the_legend_shows_every_kind_of_thing_and_the_trail_shows_over_the_box(recording):
    """The panel right of the world holds a swatch of each colour of the legend; the box's
    trail (its centre's path) is drawn over the box, so it stays visible under it."""
    path, _ = recording
    rec = round_from_log(read_log(path), 0)
    img = draw_frame(rec, len(rec.steps))
    lay = layout(rec.world)
    panel = img[:, lay.width - 230:]
    for name, colour in COLOURS.items():
        assert (panel == np.array(colour, dtype=np.uint8)).all(axis=2).sum() >= 10, name
    end = rec.steps[-1].box
    scale, h = lay.scale, round(rec.world.height * lay.scale)
    cx, cy = lay.left + int(round(end.x * scale)), lay.top + int(round(h - end.y * scale))
    around = img[cy - 3:cy + 4, cx - 3:cx + 4]
    assert (around == np.array(COLOURS["box's trail"], dtype=np.uint8)).all(axis=2).any()


def test_the_first_frame_shows_the_start_and_differs_from_the_last(recording):
    path, _ = recording
    rec = round_from_log(read_log(path), 0)
    first, last = draw_frame(rec, 0), draw_frame(rec, len(rec.steps))
    assert first.shape == last.shape and not np.array_equal(first, last)


def test_zenoh_cli_codec_prints_and_sends_our_messages():
    """Issue #4 item 4: the `sqkf` codec of the independent zenoh-cli client, registered as an entry point."""
    import json
    from importlib.metadata import entry_points

    from observer.zenoh_cli_codec import decode as cli_decode, encode_json

    assert "sqkf" in {e.name for e in entry_points(group="zenoh_cli.codecs.decoders")}
    payload = encode(RobotState(robot_id=2, alive=True, sleeping=True, pose=Pose(x=3.0, y=4.0)))
    shown = json.loads(cli_decode("k", payload))
    assert shown["schema"] == "RobotState" and shown["data"]["pose"] == {"x": 3.0, "y": 4.0, "theta": 0.0}
    assert encode_json("k", json.dumps({"schema": "RobotState", "data": shown["data"]})) == payload
    assert "not msgpack" in json.loads(cli_decode("k", b"\xc1"))["error"]
    with pytest.raises(ValueError, match="robot_id"):
        encode_json("k", '{"schema": "RobotId", "data": {"robot_id": -1}}')


def _screen_text(view, width: int, height: int | None) -> str:
    return rendered_text(screen(view, width=width, height=height), width, height or 500)


def test_at_80_by_24_the_screen_fits_with_map_robots_and_traffic(recording):
    """Issue #19: laid out for 80 × 24 first: no line wider than 80, at most 23 lines (the
    cursor has the last), a map wider than 16 columns, one line per robot, the busiest keys."""
    path, _ = recording
    text = _screen_text(view_of_recording(path, WORLD), 80, 24)
    lines = text.splitlines()
    assert len(lines) <= 23 and max(len(x) for x in lines) <= 80
    map_line = next(x for x in lines if x.count("+-") or "+---" in x)
    assert map_line.split("+")[1].count("-") >= 24  # at 80 columns the old layout left it 16
    robot_rows = [x for x in lines if re.match(r"^\s*[0-2]\s+(yes|no)\s", x)]
    assert len(robot_rows) == 3
    assert "traffic per key expression" in text and "env/events" in text


def test_a_tall_terminal_shows_traffic_and_calls_mid_run_not_only_at_the_end():
    """At 120 × 50, with more keys and calls than fit, both tables show their busiest rows."""
    view = WorldView(WORLD)
    for i in range(40):  # 40 keys, 40 methods: more than 50 lines can hold
        for k in range(i + 1):
            view.ingest(f"sqkf/{WORLD}/robot/{i}/state", encode(RobotState(robot_id=i, alive=True, sleeping=False,
                                                                          pose=Pose(x=1, y=2))), 10.0 + k * 0.01)
    text = _screen_text(view, 120, 50)
    assert len(text.splitlines()) <= 49
    assert "traffic per key expression, busiest" in text and "robot/39/state" in text


def test_robots_that_left_show_as_gone_not_awake():
    """After a robot's liveliness token goes (§2.8: it left or died), its last state is stale."""
    view = WorldView(WORLD)
    view.ingest(f"sqkf/{WORLD}/robot/0/state", encode(RobotState(robot_id=0, alive=True, sleeping=False,
                                                                 pose=Pose(x=1, y=2))), 1.0)
    assert re.search(r"│\s+0 │ yes\s+│ awake", _screen_text(view, 140, None))
    view.liveliness(f"sqkf/{WORLD}/alive/robot/0", False, 2.0)
    text = _screen_text(view, 140, None)
    assert re.search(r"│\s+0 │ no\s+│ gone", text) and "awake" not in text


def test_monitor_from_a_recording_names_the_recorded_world(recording):
    """`sqkf monitor --from FILE --once` shows the world the file's metadata names, not 'default'."""
    import os
    import subprocess
    import sys

    path, _ = recording
    done = subprocess.run([sys.executable, "-m", "sqkf", "monitor", "--from", str(path), "--once"],
                          capture_output=True, text=True, timeout=120, env={**os.environ, "COLUMNS": "100"})
    assert done.returncode == 0, done.stderr
    assert f"world {WORLD!r}" in done.stdout and "world 'default'" not in done.stdout


def _step(round_index: int, step: int) -> bytes:
    return encode(StepEvent(round=round_index, step=step, actions=(0, 0, 0), reward=0.5, r_distance=0.5,
                            r_rotation=0.0, r_obstacle=0.0, box=Pose(x=100, y=100), goal=Point(x=800, y=600),
                            moved=True, reached=False, done=False))


def test_the_monitor_gives_steps_per_second_of_the_last_window():
    """Issue #29 item 4: steps/s from the step events' arrival times (§6.3: one event a step),
    falling off once no step comes."""
    view = WorldView(WORLD)
    for i in range(21):  # 20 gaps of 0.05 s: 20 steps/s
        view.ingest(f"sqkf/{WORLD}/env/events", _step(0, i), 100.0 + 0.05 * i)
    assert view.steps_rate == pytest.approx(20.0)
    assert "20 steps/s" in _screen_text(view, 140, None)
    view.liveliness(f"sqkf/{WORLD}/alive/robot/0", True, 102.0)  # a second later, no step since
    assert view.steps_rate == pytest.approx(20 / 2.0)


def test_the_monitor_says_when_the_env_went_and_drops_its_rounds_when_a_new_one_comes():
    """The env's liveliness token (§2.8, §6.3): gone, with how long since; a new env's world
    shows nothing of the old one's rounds, and the robots no stale pose."""
    view = WorldView(WORLD)
    view.liveliness(f"sqkf/{WORLD}/alive/env", True, 10.0)
    view.ingest(f"sqkf/{WORLD}/env/events", _step(4, 7), 10.5)
    view.ingest(f"sqkf/{WORLD}/env/events", encode(RoundEvent(round=4, steps=8, reached=False, reward_sum=243.25)),
                10.6)
    view.ingest(f"sqkf/{WORLD}/robot/1/state", encode(RobotState(robot_id=1, alive=True, sleeping=True,
                                                                 pose=Pose(x=310.5, y=20.25), round=4, step=7)), 10.7)
    text = _screen_text(view, 80, 24)
    assert "243.25" in text and "(310.5, 20.2" in text and "up, last 0.1 s ago" in text
    view.liveliness(f"sqkf/{WORLD}/alive/env", False, 11.0)
    view.liveliness(f"sqkf/{WORLD}/alive/robot/1", True, 14.5)  # the clock moves on
    assert "gone 3.5 s ago" in _screen_text(view, 80, 24)
    view.liveliness(f"sqkf/{WORLD}/alive/env", True, 15.0)
    text = _screen_text(view, 80, 24)
    assert "243.25" not in text and "310.5" not in text and "gone" not in text


def test_the_robots_table_shows_who_is_acting_in_the_sequence():
    """§3.5's sequence: after step s's event robot 0 acts, robot 1 acts once its list for
    step s + 1 came, a robot that reported step s + 1 is done, and the others wait."""
    view = WorldView(WORLD)
    for rid in range(4):
        view.liveliness(f"sqkf/{WORLD}/alive/robot/{rid}", True, 1.0)
    view.ingest(f"sqkf/{WORLD}/env/events", _step(2, 9), 2.0)
    view.ingest(f"sqkf/{WORLD}/robot/1/actions", encode(ActionList(actions=(3,), is_initial_action=False, step=10)),
                2.001)
    view.ingest(f"sqkf/{WORLD}/env/report/3", encode(StepReport(robot_id=3, action=1, round=2, step=10)), 2.002)
    assert [view.turn(r) for r in range(4)] == ["acting", "acting", "waiting", "done"]
    rows = [line for line in _screen_text(view, 80, 24).splitlines() if re.match(r"^\s*[0-3]\s+yes\s", line)]
    assert [line.split()[2] for line in rows] == ["acting", "acting", "waiting", "done"]


def test_the_sparkline_is_labelled_with_its_scale_and_the_map_with_its_legend(recording):
    """Issue #29 item 4: the reward sparkline's two ends, and every mark of the map named."""
    path, seen = recording
    view = view_of_recording(path, WORLD)
    text = _screen_text(view, 80, 24)
    low, high = min(list(view.rewards)[-20:]), max(list(view.rewards)[-20:])
    assert re.search(rf"{low:.2f} [{''.join(chr(c) for c in range(0x2581, 0x2589))}]+ {high:.2f}", text)
    assert "o obst" in text and "G goal" in text and "# box" in text and "0-9" in text
    assert "…" not in text  # no number cut


def _long_round(rec, steps: int, seed: int):
    """``rec``'s world with a round of ``steps`` steps: the box driven from its start to the goal
    (reached at the last step) through seeded pushes, as a round of that length is drawn."""
    from dataclasses import replace

    rng = np.random.default_rng(seed)
    start, goal = rec.world.box, rec.world.goal
    events = []
    for k in range(1, steps + 1):
        f = k / steps
        box = Pose(x=start.x + f * (goal.x - start.x), y=start.y + f * (goal.y - start.y),
                   theta=start.theta + 0.6 * math.sin(6 * f))
        events.append(StepEvent(round=rec.round, step=k - 1, actions=tuple(int(a) for a in rng.integers(0, 6, 3)),
                                reward=float(rng.normal(0.5, 0.2)), r_distance=0.5, r_rotation=0.0, r_obstacle=0.0,
                                box=box, goal=goal, moved=True, reached=k == steps, done=k == steps))
    return replace(rec, steps=tuple(events))


def test_a_gif_of_a_200_step_round_is_at_most_1_5_mb(recording, tmp_path):
    """Issue #29 item 7: one shared palette, no dithering, each frame stored as its change."""
    path, _ = recording
    rec = _long_round(round_from_log(read_log(path), 0), 200, seed=29)
    told: list[int] = []
    gif = write_round(rec, tmp_path / "round.gif", progress=told.append)
    with Image.open(gif) as im:
        assert im.n_frames >= 200
        for k in (0, 77, 200):  # each decoded frame is the drawn one, up to the palette's rounding
            im.seek(k)
            got = np.asarray(im.convert("RGB")).astype(int)
            want = cv2.cvtColor(draw_frame(rec, k), cv2.COLOR_BGR2RGB).astype(int)
            assert np.abs(got - want).max(axis=2).mean() < 8 and (np.abs(got - want).max(axis=2) > 60).mean() < 1e-3
    assert gif.stat().st_size <= 1.5 * 1024 * 1024, gif.stat().st_size
    assert sum(told) == frames_of(rec, gif)  # the progress bar ends full


def test_the_goal_stays_visible_when_the_box_reaches_it(recording):
    """A reached round's last frame: the goal's circle and cross are drawn over the box."""
    path, _ = recording
    rec = _long_round(round_from_log(read_log(path), 0), 50, seed=3)
    img = draw_frame(rec, len(rec.steps))
    lay = layout(rec.world)
    goal = rec.world.goal
    gx, gy = lay.left + int(round(goal.x * lay.scale)), lay.top + int(round((rec.world.height - goal.y) * lay.scale))
    around = img[gy - 6:gy + 7, gx - 6:gx + 7]
    assert (around == np.array(COLOURS["goal"], dtype=np.uint8)).all(axis=2).sum() >= 10


def test_the_legend_stays_in_one_place_from_frame_to_frame(recording):
    """The outcome above it has 2 lines at the start and 4 later; the legend does not move."""
    path, _ = recording
    rec = round_from_log(read_log(path), 0)
    lay = layout(rec.world)
    first, last = draw_frame(rec, 0), draw_frame(rec, len(rec.steps))
    below = lay.top + 8 + 22 * 4 + 14  # under the outcome's four lines
    np.testing.assert_array_equal(first[below:, lay.width - 230:], last[below:, lay.width - 230:])
    assert "box at the start" in COLOURS


def _step_with(round_index: int, step: int, members: tuple[int, ...]) -> bytes:
    return encode(StepEvent(round=round_index, step=step, actions=(0, 1, 2), reward=0.5, r_distance=0.5,
                            r_rotation=0.0, r_obstacle=0.0, box=Pose(x=100, y=100), goal=Point(x=800, y=600),
                            moved=True, reached=False, done=False, members=members))


def test_the_robots_table_shows_a_robot_leaving_and_coming_back():
    """Issue #31: a robot whose link dropped is gone (the env let it go at round 3, step 40),
    then rejoining once its token is back (it plays from the next round), with both moments."""
    view = WorldView(WORLD)
    for rid in range(3):
        view.liveliness(f"sqkf/{WORLD}/alive/robot/{rid}", True, 1.0)
    view.ingest(f"sqkf/{WORLD}/env/events", _step_with(3, 40, (0, 1, 2)), 2.0)
    view.liveliness(f"sqkf/{WORLD}/alive/robot/1", False, 3.0)
    view.ingest(f"sqkf/{WORLD}/env/events", encode(RobotStatus(robot_id=1, alive=False)), 3.01)  # seen twice
    view.ingest(f"sqkf/{WORLD}/env/events", _step_with(4, 12, (0, 2)), 9.0)
    assert re.search(r"│\s+1 │ no\s+│ gone .*│ 3\.40 / … +│", _screen_text(view, 160, None))
    view.liveliness(f"sqkf/{WORLD}/alive/robot/1", True, 10.0)
    text = _screen_text(view, 160, None)
    assert re.search(r"│\s+1 │ yes\s+│ rejoining .*│ 3\.40 / 4\.12 +│", text)
    view.ingest(f"sqkf/{WORLD}/env/events", _step_with(5, 0, (0, 1, 2)), 12.0)
    assert "rejoining" not in _screen_text(view, 160, None)
