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
