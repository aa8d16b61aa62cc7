"""The tracker as a lab user meets it (issue #20; thesis Chapter 5's claim: colour blobs
tracked under uneven illumination): markers of colours of one's own at saturation 210,
calibrated once on a clean frame, then seen under each condition of a real room and
camera (`vision_service.trials`). Poses are checked against the synthetic camera's exact
ground truth (§5.4: the pose is the blob pair's midpoint and back→front heading)."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import cv2
import numpy as np
import pytest

from vision_service import lighting
from vision_service.calibration import calibrate_set
from vision_service.colours import calibrate
from vision_service.marker_file import load_markers
from vision_service.markers import MarkedObject, reconstruct
from vision_service.synthetic import ROBOT_BODY, SceneObject
from vision_service.tracker import Tracker
from vision_service.synthetic import blob_patches as _patches
from vision_service.trials import CONDITIONS, LAB_MARKERS, LAB_PALETTE, lab_camera, lab_classes, run_condition

CAMERA = lab_camera()


@pytest.fixture(scope="module")
def classes():
    return lab_classes(CAMERA)


@pytest.mark.parametrize("cond", CONDITIONS, ids=lambda c: c.name)
def test_every_object_is_found_and_no_pose_is_false_under(cond, classes):
    """Issue #20's goals, 30 seeded frames: each object ≥ 95 % correct (5 px, 10°), no false
    pose, median error ≤ 1.5 px and ≤ 2°."""
    r = run_condition(cond, lambda: Tracker(classes), CAMERA, frames=30)
    assert r.worst_rate >= 0.95, r.correct
    assert r.false_poses == 0
    assert r.median_px <= 1.5 and r.median_deg <= 2.0


def test_the_light_knobs_do_what_they_say():
    """Exposure scales, a cast tilts blue against red, a shadow band darkens only its band,
    a gradient spans its ratio, motion blur keeps the mean light."""
    flat = np.full((40, 100, 3), 100, np.uint8)
    assert lighting.exposure(flat, -0.4)[0, 0, 0] == 60
    cast = lighting.white_balance(flat, 0.1)[0, 0]
    assert (cast[0], cast[1], cast[2]) == (110, 100, 90)
    band = lighting.shadow_band(flat, 0.4, centre=0.5, width=0.3)
    assert band[0, 50, 0] == 40 and band[0, 5, 0] == 100
    ramp = lighting.gradient(flat, 5.0)
    assert ramp[0, 0, 0] == 20 and ramp[0, -1, 0] == 100
    noisy = np.random.default_rng(3).integers(0, 256, (60, 60, 3)).astype(np.uint8)
    assert abs(float(lighting.motion_blur(noisy, 7)[10:-10, 10:-10].mean()) - float(noisy[10:-10, 10:-10].mean())) < 2
    with pytest.raises(ValueError, match="ratio"):
        lighting.gradient(flat, 0.5)


def test_bands_hold_each_colour_under_a_cast_and_exposure_and_never_overlap():
    """Each band holds its colour as a ±10 % white-balance error and ±40 % exposure move it
    (measured here on the calibration frame put through those lights), is wider than the ±3
    floor the old calibration always ended on, and no hue is in two bands."""
    from vision_service.hue import band_lut, circular_stats, hue_distance
    from vision_service.synthetic import random_scene

    rng = np.random.default_rng(0)
    objects = random_scene(rng, LAB_MARKERS)
    frame = CAMERA.render(objects, rng=rng)
    regions = _patches(CAMERA, objects)
    classes = {c.name: c for c in calibrate_set(frame, regions)}
    assert all(c.half_width > 3.0 for c in classes.values())
    claimed = sum(band_lut(c.mean, c.half_width).astype(int) for c in classes.values())
    assert claimed.max() == 1
    for wb in (-0.1, 0.1):
        for ex in (-0.4, 0.4):
            lit = lighting.exposure(lighting.white_balance(frame, wb), ex)
            hsv = cv2.cvtColor(lit, cv2.COLOR_BGR2HSV_FULL)
            for name, rs in regions.items():
                hues = np.concatenate([hsv[y:y + h, x:x + w, 0].ravel() for x, y, w, h in rs])
                moved = circular_stats(hues)[0]
                assert hue_distance(moved, classes[name].mean) <= classes[name].half_width, (name, wb, ex)


def test_two_colours_too_close_to_tell_apart_are_refused():
    """Bands cannot be sized for hues nearer than twice the guard: calibration says which."""
    camera = lab_camera({**LAB_PALETTE, "amber": (252, 210, 225)})  # amber next to coral (250)
    with pytest.raises(ValueError, match="too close to another colour"):
        lab_classes(camera)


def test_a_dark_noisy_grey_floor_makes_no_blobs(classes):
    """Chroma gate: grey in deep shadow has a high saturation from noise alone (S ≥ 60 passes
    it) but little chroma; the old gate finds blobs in it, ours none."""
    rng = np.random.default_rng(11)
    dark = np.clip(rng.normal(28, 6, (492, 768, 3)), 0, 255).astype(np.uint8)
    dark = lighting.white_balance(cv2.GaussianBlur(dark, (0, 0), 1.0), 0.1)
    hsv = cv2.cvtColor(dark, cv2.COLOR_BGR2HSV_FULL)
    assert (hsv[..., 1] >= 60).mean() > 0.05  # the saturation gate alone lets much of it through
    assert sum(len(b) for b in Tracker(classes).detect(dark).values()) == 0
    ungated = [c.model_copy(update={"c_min": 0, "s_min": 60, "floor": None, "area": None}) for c in classes]
    assert sum(len(b) for b in Tracker(ungated).detect(dark).values()) > 0


def test_a_larger_disc_of_a_marker_colour_is_not_taken_for_a_marker(classes):
    """Size limits from calibration: a disc twice a marker's radius at the partner's spacing
    (the issue's 51 px false pose) is refused; without the calibrated area it is taken."""
    rng = np.random.default_rng(5)
    obj = SceneObject(LAB_MARKERS[1], (475.0, 350.0, 0.0), ROBOT_BODY)
    fx, fy = CAMERA.blob_pixels(obj)["front"]
    bx, by = CAMERA.blob_pixels(obj)["back"]
    # a jade disc as far from the front as the real back blob, on the other side
    decoy = (2 * fx - bx, 2 * fy - by, 2.2 * CAMERA.blob_radius, "jade")
    frame = CAMERA.render([obj], rng=rng, occluders=[(int(bx) - 12, int(by) - 12, 24, 24)], distractors=[decoy])
    ours = reconstruct(Tracker(classes).detect(frame), LAB_MARKERS, CAMERA.floor)
    assert ours == []  # the real back blob is hidden; the decoy is too big to be it
    unsized = [c.model_copy(update={"area": None}) for c in classes]
    assert [p.name for p in reconstruct(Tracker(unsized).detect(frame), LAB_MARKERS, CAMERA.floor)] == ["robot/0"]


def test_a_half_hidden_blob_is_centred_on_the_circle_left_of_it(classes):
    """Half a blob covered: its centroid would move 4r/3π ≈ 3.4 px; the enclosing circle of
    what is left keeps it within a pixel."""
    rng = np.random.default_rng(6)
    obj = SceneObject(LAB_MARKERS[1], (475.0, 350.0, 0.3), ROBOT_BODY)
    bx, by = CAMERA.blob_pixels(obj)["back"]
    frame = CAMERA.render([obj], rng=rng, occluders=[(int(round(bx)), int(round(by)) - 12, 12, 24)])
    (blob,) = Tracker(classes).detect(frame)["jade"]
    assert math.dist((blob.x, blob.y), (bx, by)) < 1.0


def test_the_fragments_of_one_blob_are_joined(classes):
    """A blob crossed by thin lines of the floor's grey (what noise does to a dim blob) comes
    out as one blob at its centre, not several pieces."""
    rng = np.random.default_rng(7)
    obj = SceneObject(LAB_MARKERS[1], (475.0, 350.0, 0.0), ROBOT_BODY)
    frame = CAMERA.render([obj], rng=rng)
    fx, fy = CAMERA.blob_pixels(obj)["front"]
    x, y = int(round(fx)), int(round(fy))
    cv2.line(frame, (x - 10, y), (x + 10, y), (128, 128, 128), 2)
    cv2.line(frame, (x, y - 10), (x, y + 10), (128, 128, 128), 2)
    blobs = Tracker(classes).detect(frame)["olive"]
    assert len(blobs) == 1 and math.dist((blobs[0].x, blobs[0].y), (fx, fy)) < 1.0


def test_more_than_eight_colours_are_told_apart():
    """Sixteen class bits: twelve colours, six objects, every pose found."""
    hues = [round(i * 256 / 12) % 256 for i in range(12)]
    palette = {f"c{i}": (h, 210, 225) for i, h in enumerate(hues)}
    markers = [MarkedObject(f"robot/{i}", f"c{2 * i}", f"c{2 * i + 1}", 40.0) for i in range(6)]
    camera = lab_camera(palette)
    classes = lab_classes(camera, markers)
    r = run_condition(CONDITIONS[0], lambda: Tracker(classes), camera, frames=5, markers=markers)
    assert r.worst_rate == 1.0 and r.false_poses == 0


def _write(path, data) -> str:
    path.write_text(data if isinstance(data, str) else json.dumps(data))
    return str(path)


def test_a_marker_file_names_each_objects_colours_in_json_or_toml(tmp_path):
    """Markers as data: the same markers read from JSON and from TOML."""
    spec = {"objects": [{"name": "box", "front": "coral", "back": "amber", "spacing": 50, "size": [120, 80]},
                        {"name": "robot/0", "front": "olive", "back": "jade", "spacing": 30}]}
    toml = ('[[objects]]\nname = "box"\nfront = "coral"\nback = "amber"\nspacing = 50\nsize = [120, 80]\n'
            '[[objects]]\nname = "robot/0"\nfront = "olive"\nback = "jade"\nspacing = 30\n')
    a = load_markers(_write(tmp_path / "m.json", spec))
    b = load_markers(_write(tmp_path / "m.toml", toml))
    assert a == b == LAB_MARKERS[:2]


@pytest.mark.parametrize("objects, said", [
    ([{"name": "box", "front": "red", "back": "red", "spacing": 50}], "front and back must differ"),
    ([{"name": "box", "front": "red", "back": "blue", "spacing": -1}], "objects.0.spacing"),
    ([{"name": f"robot/{i}", "front": f"a{i}", "back": f"b{i}", "spacing": 30} for i in range(9)],
     "at most 16"),
], ids=["one colour", "spacing", "too many colours"])
def test_a_wrong_marker_file_is_refused_naming_the_field(objects, said, tmp_path):
    with pytest.raises(ValueError, match=said):
        load_markers(_write(tmp_path / "m.json", {"objects": objects}))


def test_calibrating_ones_own_markers_from_the_command_line_tracks_them(tmp_path):
    """`sqkf vision calibrate` with the user's marker file, patches named by them, the floor
    homography written where asked: the classes it writes find every object of a new frame."""
    from vision_service.colours import load_classes

    rng = np.random.default_rng(0)
    from vision_service.synthetic import random_scene

    objects = random_scene(rng, LAB_MARKERS)
    image = tmp_path / "lab.png"
    cv2.imwrite(str(image), CAMERA.render(objects, rng=rng))
    markers = _write(tmp_path / "markers.json", {"objects": [
        {"name": m.name, "front": m.front, "back": m.back, "spacing": m.spacing} for m in LAB_MARKERS]})
    patches = [f"--patch={c}:{x},{y},{w},{h}" for c, rs in _patches(CAMERA, objects).items() for x, y, w, h in rs]
    corners = [(0, 0), (950, 0), (950, 700), (0, 700)]
    points = [f"--floor-point={p[0]:.2f},{p[1]:.2f}={wx},{wy}"
              for p, (wx, wy) in zip(CAMERA.floor.to_pixel(corners), corners)]
    cli = [sys.executable, "-m", "sqkf", "vision", "calibrate", str(image), "--markers", markers,
           "--out", str(tmp_path / "colours.json")]
    done = subprocess.run([*cli, *patches, *points, "--floor-out", str(tmp_path / "floor.json")],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "coral: hue" in done.stdout and "floor ->" in done.stdout
    classes = load_classes(tmp_path / "colours.json")
    r = run_condition(CONDITIONS[5], lambda: Tracker(classes), CAMERA, frames=5)  # under a colour cast
    assert r.worst_rate == 1.0 and r.false_poses == 0
    missing = subprocess.run([*cli, *patches[2:]], capture_output=True, text=True, timeout=120)
    assert missing.returncode == 2 and "no patch for" in missing.stdout + missing.stderr
    floorless = subprocess.run([*cli, *patches, *points], capture_output=True, text=True, timeout=120)
    assert floorless.returncode == 2 and "--floor-out" in floorless.stdout + floorless.stderr


def test_the_method_as_written_is_kept_beside_ours(classes):
    """`--method as-written` / `calibrate`: each colour alone, its band k·σ (the ±3 floor)."""
    rng = np.random.default_rng(0)
    from vision_service.synthetic import random_scene

    objects = random_scene(rng, LAB_MARKERS)
    frame = CAMERA.render(objects, rng=rng)
    regions = _patches(CAMERA, objects)
    alone = [calibrate(n, frame, rs, adaptive=False) for n, rs in regions.items()]
    assert all(c.band is None and c.half_width == max(1.2 * c.sigma, 3.0) for c in alone)
    together = calibrate_set(frame, regions)
    assert all(c.band is not None and c.area is not None and c.c_min > 0 for c in together)


def test_the_white_balance_is_held_to_the_calibration_floors(classes):
    """A green tint (no cast the bands were sized for) and a 15 % cast: each frame's greys are
    brought back to the calibration background's colour first, so every object is found;
    without that hold, the shifted colours fall out of their bands."""
    from vision_service.synthetic import random_scene

    def tinted(frame, gains):
        return np.clip(frame.astype(np.float32) * np.array(gains, np.float32), 0, 255).astype(np.uint8)

    held, loose = Tracker(classes), Tracker([c.model_copy(update={"floor": None}) for c in classes])
    found = {"held": 0, "loose": 0}
    for f in range(10):
        rng = np.random.default_rng([13, f])
        objects = random_scene(rng, LAB_MARKERS)
        frame = CAMERA.render(objects, rng=rng)
        for gains in ((0.92, 1.12, 0.92), (1.15, 1.0, 0.85)):
            lit = tinted(frame, gains)
            for name, tracker in (("held", held), ("loose", loose)):
                found[name] += len(reconstruct(tracker.detect(lit), LAB_MARKERS, CAMERA.floor))
    assert found["held"] == 10 * 2 * 4
    assert found["loose"] < found["held"]


@pytest.mark.parametrize("cond", [c for c in CONDITIONS if c.name in ("white balance −10 %", "exposure +40 %",
                                                                      "half a blob occluded", "lighting combined")],
                         ids=lambda c: c.name)
def test_colours_calibrated_one_by_one_hold_too(cond):
    """`calibrate(name, image, patches)` per colour, as code written before issue #20 calls it,
    now sizes each class from the data too; the tracker gives a hue two bands claim to the
    nearer colour, so such classes meet the same goals."""
    from vision_service.synthetic import random_scene

    rng = np.random.default_rng(0)
    objects = random_scene(rng, LAB_MARKERS)
    frame = CAMERA.render(objects, rng=rng)
    classes = [calibrate(n, frame, rs) for n, rs in _patches(CAMERA, objects).items()]
    tracker = Tracker(classes)
    claimed = [bin(int(v)).count("1") for v in tracker._lut]
    assert max(claimed) == 1  # no hue in two classes
    r = run_condition(cond, lambda: tracker, CAMERA, frames=20)
    assert r.worst_rate >= 0.95 and r.false_poses == 0
