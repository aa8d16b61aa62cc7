"""Robustness trials of the tracker as a lab user meets it (issue #20): markers of colours
of one's own, painted less saturated than pure colour, calibrated once on a clean frame and
then seen under the lighting of a real room (`vision_service.lighting`), half hidden, among
stray discs of marker colours and at the frame's border. Every frame is seeded and drawn
by the synthetic camera, so its ground truth is exact; a pose is correct within 5 px and
10° of the truth, and any other pose reported is a false one."""

from __future__ import annotations

import math
import statistics
from dataclasses import dataclass, field, replace
from typing import Callable, Sequence

import numpy as np

from vision_service.calibration import Tuning, calibrate_alone, calibrate_set
from vision_service.classes import ColourClass
from vision_service.lighting import Lighting, apply
from vision_service.markers import MarkedObject, reconstruct
from vision_service.synthetic import (BOX_BODY, ROBOT_BODY, Camera, Palette, SceneObject, blob_patches,
                                      default_camera, random_scene)
from vision_service.tracker import Tracker

__all__ = ["LAB_PALETTE", "LAB_MARKERS", "Condition", "CONDITIONS", "TrialResult", "lab_camera", "lab_classes",
           "run_condition", "CORRECT_PX", "CORRECT_DEG"]

CORRECT_PX, CORRECT_DEG = 5.0, 10.0

# eight hues of our own, spaced round the circle, one straddling red's wrap, at saturation 210
LAB_PALETTE: Palette = {"coral": (250, 210, 225), "amber": (26, 210, 225), "olive": (58, 210, 225),
                        "jade": (90, 210, 225), "teal": (122, 210, 225), "azure": (154, 210, 225),
                        "indigo": (186, 210, 225), "plum": (218, 210, 225)}
LAB_MARKERS = [MarkedObject("box", "coral", "amber", 50.0), MarkedObject("robot/0", "olive", "jade", 30.0),
               MarkedObject("robot/1", "teal", "azure", 30.0), MarkedObject("robot/2", "indigo", "plum", 30.0)]


@dataclass(frozen=True)
class Condition:
    name: str
    lighting: Lighting = Lighting()
    occlude: bool = False  # half of every object's back blob hidden
    distractors: bool = False  # stray discs of marker colours, larger or smaller than a marker
    border: bool = False  # objects against the frame's edge, blobs cut by it


CONDITIONS = [
    Condition("clean"),
    Condition("gradient 5:1", Lighting(gradient=5.0)),
    Condition("shadow band 0.4×", Lighting(shadow=0.4)),
    Condition("exposure +40 %", Lighting(exposure=0.4)),
    Condition("exposure −40 %", Lighting(exposure=-0.4)),
    Condition("white balance +10 %", Lighting(white_balance=0.1)),
    Condition("white balance −10 %", Lighting(white_balance=-0.1)),
    Condition("JPEG q60", Lighting(jpeg=60)),
    Condition("blur σ 1.5", Lighting(blur=1.5)),
    Condition("motion blur 7 px", Lighting(motion=7, motion_angle=0.6)),
    Condition("half a blob occluded", occlude=True),
    Condition("same-hue distractors", distractors=True),
    Condition("objects at the border", border=True),
    Condition("lighting combined", Lighting(gradient=3.0, shadow=0.5, exposure=-0.2, white_balance=0.06, jpeg=75,
                                            blur=0.8)),
]


def lab_camera(palette: Palette | None = None) -> Camera:
    """The synthetic overhead camera with the lab's markers; its own light even (the
    conditions bring the unevenness), a little vignetting and sensor noise."""
    return Camera(default_camera(), gradient=1.0, vignette=0.25, noise=4.0, palette=palette or LAB_PALETTE)


def lab_classes(camera: Camera, markers: Sequence[MarkedObject] = LAB_MARKERS, seed: int = 0,
                tuning: Tuning | None = None, adaptive: bool = True) -> list[ColourClass]:
    """One calibration on one clean frame, as a user does it: a patch on every blob.
    ``adaptive=False``: each colour calibrated alone at the old defaults (the tracker before issue #20)."""
    rng = np.random.default_rng(seed)
    objects = random_scene(rng, markers)
    frame = camera.render(objects, rng=rng)
    regions = blob_patches(camera, objects)
    if adaptive:
        return calibrate_set(frame, regions, tuning)
    return [calibrate_alone(name, frame, rs) for name, rs in regions.items()]


@dataclass
class TrialResult:
    condition: str
    seen: dict[str, int] = field(default_factory=dict)  # frames in which the object was in view
    correct: dict[str, int] = field(default_factory=dict)
    false_poses: int = 0
    errors_px: list[float] = field(default_factory=list)
    errors_deg: list[float] = field(default_factory=list)

    @property
    def worst_rate(self) -> float:
        """The least share of frames in which an object's pose came out correct."""
        return min(self.correct.get(n, 0) / s for n, s in self.seen.items() if s) if self.seen else 0.0

    @property
    def median_px(self) -> float:
        return statistics.median(self.errors_px) if self.errors_px else math.nan

    @property
    def median_deg(self) -> float:
        return statistics.median(self.errors_deg) if self.errors_deg else math.nan


def _border_scene(rng: np.random.Generator, camera: Camera, markers: Sequence[MarkedObject]) -> list[SceneObject]:
    """Each object a little inside one edge of the frame, turned so a blob meets the edge."""
    w, h = camera.size
    out = []
    for i, m in enumerate(markers):
        edge = i % 4
        along = rng.uniform(0.25, 0.75)
        inset = rng.uniform(10.0, 20.0)  # a blob 24 px from the centre, 8 px round: cut by the edge
        px = [(inset, along * h), (w - inset, along * h), (along * w, inset), (along * w, h - inset)][edge]
        x, y = camera.floor.to_world([px])[0]
        toward = [math.pi, 0.0, math.pi / 2, -math.pi / 2][edge] + rng.uniform(-0.5, 0.5)
        out.append(SceneObject(m, (float(x), float(y), toward), BOX_BODY if m.name == "box" else ROBOT_BODY))
    return out


def _scene(cond: Condition, rng: np.random.Generator, camera: Camera, markers: Sequence[MarkedObject]):
    objects = _border_scene(rng, camera, markers) if cond.border else random_scene(rng, markers)
    occluders, distractors = [], []
    r = camera.blob_radius
    if cond.occlude:
        for o in objects:
            bx, by = camera.blob_pixels(o)["back"]
            side = int(rng.integers(4))
            x0, y0 = int(round(bx)), int(round(by))
            occluders.append([(x0, y0 - 12, 12, 24), (x0 - 12, y0 - 12, 12, 24),
                              (x0 - 12, y0, 24, 12), (x0 - 12, y0 - 12, 24, 12)][side])
    if cond.distractors:
        blobs = [p for o in objects for p in camera.blob_pixels(o).values()]
        colours = sorted({c for m in markers for c in (m.front, m.back)})
        # at a partner's spacing from a real front blob, opposite its real back blob: only the size gives
        # them away (the box's decoy larger than a marker, a robot's smaller, so neither touches a marker)
        for o, scale in zip(objects[:2], (2.2, 0.45)):
            fx, fy = camera.blob_pixels(o)["front"]
            bx, by = camera.blob_pixels(o)["back"]
            distractors.append((2 * fx - bx, 2 * fy - by, scale * r, o.marker.back))
        w, h = camera.size
        while len(distractors) < 6:
            x, y = rng.uniform(30, w - 30), rng.uniform(30, h - 30)
            if all(math.dist((x, y), b) > 45 for b in blobs):
                distractors.append((x, y, float(rng.choice([0.4, 2.2])) * r, str(rng.choice(colours))))
    return objects, occluders, distractors


def _in_view(camera: Camera, o: SceneObject) -> bool:
    w, h = camera.size
    return all(0 <= x < w and 0 <= y < h for x, y in camera.blob_pixels(o).values())


def run_condition(cond: Condition, tracker_of: Callable[[], Tracker], camera: Camera, frames: int = 30,
                  seed: int = 1, markers: Sequence[MarkedObject] = LAB_MARKERS) -> TrialResult:
    """``frames`` seeded frames of ``cond``; each object's pose checked against the truth."""
    tracker = tracker_of()
    res = TrialResult(cond.name)
    for f in range(frames):
        rng = np.random.default_rng([seed, f])
        objects, occluders, distractors = _scene(cond, rng, camera, markers)
        lit = replace(cond.lighting, gradient_angle=float(rng.uniform(0, 2 * math.pi)),  # light from anywhere
                      shadow_centre=float(rng.uniform(0.2, 0.8)))
        frame = apply(camera.render(objects, rng=rng, occluders=occluders, distractors=distractors), lit)
        estimates = {p.name: p for p in reconstruct(tracker.detect(frame), markers, camera.floor)}
        for o in objects:
            name = o.marker.name
            est = estimates.pop(name, None)
            whole = _in_view(camera, o)
            if whole:
                res.seen[name] = res.seen.get(name, 0) + 1
            if est is None:
                continue
            truth_px = camera.floor.to_pixel([o.pose[:2]])[0]
            est_px = camera.floor.to_pixel([(est.x, est.y)])[0]
            err_px = math.dist(truth_px, est_px)
            err_deg = abs(math.degrees((est.theta - o.pose[2] + math.pi) % (2 * math.pi) - math.pi))
            if err_px > CORRECT_PX or err_deg > CORRECT_DEG:
                res.false_poses += 1
            elif whole:  # one half out of the frame may still be found right: neither counted nor false
                res.correct[name] = res.correct.get(name, 0) + 1
                res.errors_px.append(err_px)
                res.errors_deg.append(err_deg)
        res.false_poses += len(estimates)  # poses of objects that are not in the frame
    return res
