"""The vision agent's tracker (thesis §5.2–5.4) on seeded synthetic frames with a 3:1
illumination gradient, vignetting and noise, and on a real image nobody here drew."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from vision_service.camera import FloorCamera
from vision_service.colours import ColourClass, calibrate, load_classes, save_classes
from vision_service.hue import circular_stats, linear_stats
from vision_service.markers import default_layout, reconstruct
from vision_service.synthetic import Camera, SceneObject, default_camera, random_scene, sample_classes
from vision_service.tracker import Tracker

LAYOUT = default_layout(3)
FLOOR = default_camera()
CAM = Camera(FLOOR, gradient=3.0, vignette=0.25, noise=4.0)


def scene(rng: np.random.Generator) -> list[SceneObject]:
    return random_scene(rng, LAYOUT)


def calibrated(rng: np.random.Generator) -> list[ColourClass]:
    """§5.4.2's off-line step: sample patches of every blob colour on one frame."""
    objs = scene(rng)
    return sample_classes(CAM, objs, CAM.render(objs, rng=rng))


def errors(tracker: Tracker, frames: int, seed: int) -> tuple[list[float], list[float], int]:
    rng = np.random.default_rng(seed)
    pos, head, missing = [], [], 0
    for _ in range(frames):
        objs = scene(rng)
        est = {p.name: p for p in reconstruct(tracker.detect(CAM.render(objs, rng=rng)), LAYOUT, FLOOR)}
        for o in objs:
            p = est.get(o.marker.name)
            if p is None:
                missing += 1
                continue
            pos.append(math.dist(FLOOR.to_pixel([o.pose[:2]])[0], FLOOR.to_pixel([(p.x, p.y)])[0]))
            head.append(abs((p.theta - o.pose[2] + math.pi) % (2 * math.pi) - math.pi))
    return pos, head, missing


@pytest.fixture(scope="module")
def classes() -> list[ColourClass]:
    return calibrated(np.random.default_rng(100))


def test_circular_statistics_survive_reds_wrap_and_the_plain_ones_do_not():
    """vision_style.md §A2: hues {250…6} (full range) have a mean near 0 and a small σ."""
    hues = np.array([250, 252, 254, 0, 2, 4, 6])
    mean, sigma = circular_stats(hues)
    assert min(mean, 256 - mean) < 1.0 and sigma < 6.0
    lmean, lsigma = linear_stats(hues)
    assert lmean > 100 and lsigma > 100


def test_poses_of_box_and_robots_are_found_within_a_pixel_and_a_degree_or_two(classes):
    """§5.4 on 40 seeded frames: median position error ≤ 1.5 px and heading error ≤ 2° for
    the box and every robot, despite a 3:1 illumination gradient, vignetting and noise."""
    pos, head, missing = errors(Tracker(classes), 40, seed=7)
    assert missing == 0
    assert np.median(pos) <= 1.5 and math.degrees(float(np.median(head))) <= 2.0


def test_frames_without_markers_give_no_poses(classes):
    """The grey floor, obstacles and noise alone: the S/V gate and the spacing check leave nothing."""
    rng = np.random.default_rng(3)
    tracker = Tracker(classes)
    for _ in range(10):
        frame = CAM.render([], obstacles=[tuple(rng.uniform([50, 50, 10], [900, 650, 40])) for _ in range(8)], rng=rng)
        assert reconstruct(tracker.detect(frame), LAYOUT, FLOOR) == []


def test_the_thesis_method_as_written_loses_red_at_the_wrap(classes):
    """As written (plain mean ± 1.2σ on hue only), red's band is nonsense: the box, red in
    front, is not found; our method finds it on the same frames."""
    thesis, ours = Tracker(classes, method="thesis"), Tracker(classes)
    rng = np.random.default_rng(11)
    found_thesis = found_ours = 0
    for _ in range(5):
        frame = CAM.render(scene(rng), rng=rng)
        found_thesis += any(p.name == "box" for p in reconstruct(thesis.detect(frame), LAYOUT, FLOOR))
        found_ours += any(p.name == "box" for p in reconstruct(ours.detect(frame), LAYOUT, FLOOR))
    assert found_ours == 5 and found_thesis < 5


def test_the_classifier_finds_a_sampled_hue_across_the_brightness_range_of_a_real_colour_wheel():
    """scikit-image's bundled colour wheel (a real image, darkening towards the rim): a hue
    sampled at one spot is found along its whole radius, and not a quarter-turn away."""
    from skimage import data

    wheel = cv2.cvtColor(data.colorwheel(), cv2.COLOR_RGB2BGR)
    h, w = wheel.shape[:2]
    cx, cy, radius = w / 2, h / 2, min(w, h) / 2

    def along(angle: float, r0: float, r1: float) -> list[tuple[int, int]]:
        return [(int(cx + r * math.cos(angle)), int(cy + r * math.sin(angle))) for r in np.linspace(r0, r1, 40)]

    angle = math.radians(30)
    x, y = along(angle, 0.55 * radius, 0.55 * radius)[0]
    cls = calibrate("sample", wheel, [(x - 2, y - 2, 5, 5)], k=2.5)
    bits = Tracker([cls]).classify(wheel)
    hsv = cv2.cvtColor(wheel, cv2.COLOR_BGR2HSV_FULL)
    ray = [(px, py) for px, py in along(angle, 0.3 * radius, 0.85 * radius) if hsv[py, px, 2] >= 30]
    values = [int(hsv[py, px, 2]) for px, py in ray]
    assert max(values) - min(values) > 60  # the ray does cross a real range of brightness
    assert np.mean([bits[py, px] == 1 for px, py in ray]) >= 0.9
    assert np.mean([bits[py, px] == 1 for px, py in along(angle + math.pi / 2, 0.3 * radius, 0.85 * radius)]) == 0.0


def test_floor_camera_fits_a_homography_from_four_points_and_refuses_three():
    truth = default_camera()
    world = [(0, 0), (950, 0), (950, 700), (0, 700), (475, 350)]
    fitted = FloorCamera.fit(truth.to_pixel(world), world)
    np.testing.assert_allclose(fitted.to_world(truth.to_pixel([(123.0, 456.0)])), [[123.0, 456.0]], atol=1e-6)
    with pytest.raises(ValueError, match="at least 4"):
        FloorCamera.fit([(0, 0), (1, 0), (0, 1)], [(0, 0), (1, 0), (0, 1)])


def test_calibration_round_trips_through_json_and_refuses_a_grey_patch(classes, tmp_path):
    path = tmp_path / "colours.json"
    save_classes(path, classes)
    assert load_classes(path) == classes
    grey = np.full((50, 50, 3), 128, np.uint8)
    with pytest.raises(ValueError, match="no coloured pixels"):
        calibrate("grey", grey, [(10, 10, 8, 8)])
    with pytest.raises(ValueError, match="not a colour calibration"):
        load_classes(tmp_path / "missing.json")


def test_markers_of_different_colours_that_touch_are_told_apart(classes):
    """Robots pushing stand against the box: their blobs touch the box's, yet all four poses come out."""
    from protocol.actions import contact_point_world, push_direction_world
    from vision_service.synthetic import BOX_BODY, ROBOT_BODY

    rng = np.random.default_rng(4)
    tracker = Tracker(classes)
    for actions in [(5, 1, 0), (0, 2, 3), (4, 5, 1), (2, 3, 4)]:
        box = (500.0, 350.0, float(rng.uniform(-math.pi, math.pi)))
        objs = [SceneObject(LAYOUT[0], box, BOX_BODY)]
        for i, k in enumerate(actions):
            x, y = contact_point_world(box, k)
            dx, dy = push_direction_world(box, k)
            objs.append(SceneObject(LAYOUT[i + 1], (x, y, math.atan2(dy, dx)), ROBOT_BODY))
        est = {p.name: p for p in reconstruct(tracker.detect(CAM.render(objs, rng=rng)), LAYOUT, FLOOR)}
        assert set(est) == {"box", "robot/0", "robot/1", "robot/2"}
        assert math.dist((est["box"].x, est["box"].y), box[:2]) < 2.0


def test_a_stray_blob_of_a_robot_colour_makes_no_extra_pose(classes):
    """Domain knowledge (§5.4): a blob without a partner at the known spacing is rejected."""
    from vision_service.markers import MarkedObject

    rng = np.random.default_rng(8)
    objs = scene(rng)
    lone = SceneObject(MarkedObject("stray", "green", "green", 1.0), (120.0, 620.0, 0.0), (1.0, 1.0))
    est = reconstruct(Tracker(classes).detect(CAM.render(objs + [lone], rng=rng)), LAYOUT, FLOOR)
    assert sorted(p.name for p in est) == ["box", "robot/0", "robot/1", "robot/2"]
    assert all(math.dist((p.x, p.y), (120.0, 620.0)) > 50 for p in est)


def test_sqkf_vision_calibrate_writes_classes_a_tracker_can_use(tmp_path):
    """The off-line step (§5.4.2) from a real image file and pixel regions, plus the floor homography."""
    import subprocess
    import sys

    rng = np.random.default_rng(21)
    objs = scene(rng)
    image = tmp_path / "calib.png"
    cv2.imwrite(str(image), CAM.render(objs, rng=rng))
    patches = []
    for o in objs:
        for part, colour in (("front", o.marker.front), ("back", o.marker.back)):
            x, y = CAM.blob_pixels(o)[part]
            patches += ["--patch", f"{colour}:{int(x) - 3},{int(y) - 3},6,6"]
    world = [(0, 0), (950, 0), (950, 700), (0, 700)]
    floor_args = [a for w, p in zip(world, FLOOR.to_pixel(world))
                  for a in ("--floor-point", f"{p[0]:.3f},{p[1]:.3f}={w[0]},{w[1]}")]
    out = tmp_path / "colours.json"
    run = subprocess.run([sys.executable, "-m", "sqkf", "vision", "calibrate", str(image), *patches,
                          *floor_args, "--out", str(out), "--floor-out", str(tmp_path / "colours.floor.json")],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    loaded = load_classes(out)
    assert {c.name for c in loaded} == {"red", "yellow", "green", "cyan", "magenta", "blue"}
    floor = FloorCamera.load(tmp_path / "colours.floor.json")
    pos, _, missing = errors(Tracker(loaded), 5, seed=9)
    assert missing == 0 and np.median(pos) <= 1.5
    np.testing.assert_allclose(floor.to_world(FLOOR.to_pixel([(300.0, 200.0)])), [[300.0, 200.0]], atol=1e-3)


def test_a_video_file_source_feeds_the_vision_agent(classes, tmp_path):
    """cv2.VideoCapture on a real file: every frame becomes a VisionPoses message."""
    from protocol.codec import decode
    from protocol.keys import Keys
    from protocol.models import VisionPoses
    from transport.inprocess import InProcessTransport
    from vision_service.service import CameraVision
    from vision_service.sources import open_source

    rng = np.random.default_rng(12)
    path = tmp_path / "clip.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10, CAM.size)
    for _ in range(6):
        writer.write(CAM.render(scene(rng), rng=rng))
    writer.release()
    transport, keys = InProcessTransport(), Keys("v")
    got: list[VisionPoses] = []
    transport.subscribe(keys.vision_poses, lambda k, p: got.append(decode(p, VisionPoses)))
    import threading

    source = open_source(f"file:{path}")
    n = CameraVision(transport, keys, source, Tracker(classes), LAYOUT, FLOOR).run(threading.Event())
    source.close()
    assert n == 6 and [m.frame for m in got] == list(range(6))
    assert sum(len(m.poses) == 4 for m in got) >= 5  # JPEG-compressed frames, still found
    with pytest.raises(ValueError, match="cannot be opened"):
        open_source(f"file:{tmp_path / 'missing.avi'}")


def test_the_synthetic_camera_draws_a_recorded_world_and_finds_its_box(recording_path):
    """Issue #6 item 4: the recorded world (an MCAP of a real run) drawn step by step; each
    step's estimate puts the box where the recording says it was."""
    from protocol.codec import decode
    from protocol.keys import Keys
    from protocol.models import StepEvent, VisionPoses
    from transport.mcap_log import read_log
    from transport.inprocess import InProcessTransport
    from vision_service.service import SyntheticVision

    transport, keys = InProcessTransport(), Keys("obs")
    got: list[VisionPoses] = []
    transport.subscribe(keys.vision_poses, lambda k, p: got.append(decode(p, VisionPoses)))
    classes = calibrated(np.random.default_rng(100))
    vision = SyntheticVision(transport, keys, CAM, Tracker(classes), LAYOUT, np.random.default_rng(1))
    shown = vision.replay(read_log(recording_path))
    vision.close()
    steps = {(e.round, e.step): e for e in (decode(m.payload, StepEvent) for m in read_log(recording_path)
                                             if m.schema == "StepEvent")}
    assert shown == len(steps) == len(got) > 0
    errors_px = []
    for msg in got:
        box = next(p for p in msg.poses if p.name == "box")
        truth = steps[(msg.round, msg.step)].box
        errors_px.append(math.dist(FLOOR.to_pixel([(box.x, box.y)])[0], FLOOR.to_pixel([(truth.x, truth.y)])[0]))
    assert np.median(errors_px) <= 1.5
