"""A synthetic overhead camera: draws the world top-down (floor, obstacles, the box and the
robots with their coloured blobs) through a floor homography, then spoils it the way a
real camera does: an illumination gradient, vignetting and sensor noise. Seeded, with
exact ground truth, so the tracker can be tested against known poses."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import cv2
import numpy as np

from vision_service.camera import FloorCamera
from vision_service.calibration import calibrate_alone, calibrate_set
from vision_service.classes import ColourClass
from vision_service.markers import MarkedObject

__all__ = ["HUES", "Palette", "DEFAULT_PALETTE", "SceneObject", "Camera", "bgr_of_hue", "default_camera", "random_scene", "sample_classes", "blob_patches"]

# COLOR_BGR2HSV_FULL hue of each blob colour (0..255 for 0..360°)
HUES = {"red": 0, "orange": 21, "yellow": 43, "lime": 64, "green": 85, "cyan": 128, "blue": 170, "violet": 191,
        "magenta": 213}


def bgr_of_hue(hue: int, s: int = 255, v: int = 230) -> tuple[int, int, int]:
    px = cv2.cvtColor(np.array([[[hue, s, v]]], np.uint8), cv2.COLOR_HSV2BGR_FULL)[0, 0]
    return int(px[0]), int(px[1]), int(px[2])


@dataclass(frozen=True)
class SceneObject:
    marker: MarkedObject
    pose: tuple[float, float, float]  # world x, y, heading
    body: tuple[float, float]  # length, width of what carries the blobs (box, or a robot's plate)


def default_camera(width: int = 768, height: int = 492, world: tuple[float, float] = (950.0, 700.0)) -> FloorCamera:
    """A camera looking down at the whole floor, slightly off-axis (a mild keystone)."""
    ww, wh = world
    corners_world = [(0, 0), (ww, 0), (ww, wh), (0, wh)]
    m = 14
    corners_px = [(m, height - m), (width - m, height - m - 6), (width - m - 18, m), (m + 10, m + 4)]
    return FloorCamera.fit(corners_px, corners_world)


Palette = dict[str, tuple[int, int, int]]  # colour name -> (hue, saturation, value), HSV_FULL
DEFAULT_PALETTE: Palette = {name: (hue, 255, 230) for name, hue in HUES.items()}


class Camera:
    def __init__(self, floor: FloorCamera, size: tuple[int, int] = (768, 492), *, gradient: float = 3.0,
                 vignette: float = 0.25, noise: float = 4.0, blob_radius: float = 8.0,
                 palette: Palette | None = None) -> None:
        if gradient < 1 or not 0 <= vignette < 1 or noise < 0 or blob_radius <= 0:
            raise ValueError("gradient >= 1, 0 <= vignette < 1, noise >= 0, blob_radius > 0")
        self.floor, self.size = floor, size
        self.palette = dict(DEFAULT_PALETTE if palette is None else palette)
        self.gradient, self.vignette, self.noise, self.blob_radius = gradient, vignette, noise, blob_radius
        w, h = size
        xs = np.linspace(1.0 / gradient, 1.0, w)  # brightest at the right, `gradient`:1 across the frame
        yy, xx = np.mgrid[0:h, 0:w]
        r2 = ((xx - w / 2) / (w / 2)) ** 2 + ((yy - h / 2) / (h / 2)) ** 2
        self._gain = (xs[None, :] * (1.0 - vignette * r2 / 2.0)).astype(np.float32)[..., None]

    def blob_pixels(self, obj: SceneObject) -> dict[str, tuple[float, float]]:
        """Ground truth: where the object's front and back blob centres appear."""
        x, y, a = obj.pose
        half = obj.marker.spacing / 2
        f = (x + half * math.cos(a), y + half * math.sin(a))
        b = (x - half * math.cos(a), y - half * math.sin(a))
        pf, pb = self.floor.to_pixel([f, b])
        return {"front": (float(pf[0]), float(pf[1])), "back": (float(pb[0]), float(pb[1]))}

    def _colour(self, name: str) -> tuple[int, int, int]:
        if name not in self.palette:
            raise ValueError(f"colour {name!r}: not in the camera's palette ({', '.join(sorted(self.palette))})")
        return bgr_of_hue(*self.palette[name])

    def render(self, objects: Sequence[SceneObject], obstacles: Sequence[Sequence[float]] = (),
               rng: np.random.Generator | None = None, occluders: Sequence[tuple[int, int, int, int]] = (),
               distractors: Sequence[tuple[float, float, float, str]] = ()) -> np.ndarray:
        """One BGR frame; ``rng`` (seeded by the caller) draws the noise. ``occluders`` (x, y, w, h
        pixel rectangles) cover what is under them with a pale body; ``distractors`` (x, y, radius
        in pixels, colour name) are stray discs of a marker colour."""
        w, h = self.size
        img = np.full((h, w, 3), 128, np.uint8)  # grey floor: no stable hue, the S/V gate's job
        for ox, oy, r in obstacles:
            c = self.floor.to_pixel([(ox, oy)])[0]
            e = self.floor.to_pixel([(ox + r, oy)])[0]
            cv2.circle(img, (int(round(c[0])), int(round(c[1]))), max(1, int(round(math.dist(c, e)))), (70, 70, 70),
                       -1, cv2.LINE_AA)
        for obj in objects:
            x, y, a = obj.pose
            hl, hw = obj.body[0] / 2, obj.body[1] / 2
            ca, sa = math.cos(a), math.sin(a)
            corners = [(x + ca * u - sa * v, y + sa * u + ca * v) for u, v in ((-hl, -hw), (hl, -hw), (hl, hw), (-hl, hw))]
            poly = np.round(self.floor.to_pixel(corners) * 16).astype(np.int32)  # 4 bits of sub-pixel precision
            cv2.fillPoly(img, [poly], (150, 165, 175), cv2.LINE_AA, shift=4)  # a pale, unsaturated body
            for part, colour in (("front", obj.marker.front), ("back", obj.marker.back)):
                px = self.blob_pixels(obj)[part]
                cv2.circle(img, (int(round(px[0] * 16)), int(round(px[1] * 16))), int(round(self.blob_radius * 16)),
                           self._colour(colour), -1, cv2.LINE_AA, shift=4)
        for x, y, r, colour in distractors:
            cv2.circle(img, (int(round(x * 16)), int(round(y * 16))), int(round(r * 16)), self._colour(colour), -1,
                       cv2.LINE_AA, shift=4)
        for x, y, w_, h_ in occluders:
            cv2.rectangle(img, (x, y), (x + w_ - 1, y + h_ - 1), (150, 165, 175), -1)
        frame = img.astype(np.float32) * self._gain
        if self.noise > 0:
            gen = rng if rng is not None else np.random.default_rng(0)
            frame += gen.normal(0.0, self.noise, frame.shape).astype(np.float32)
        return np.clip(frame, 0, 255).astype(np.uint8)


BOX_BODY, ROBOT_BODY = (120.0, 80.0), (30.0, 30.0)  # the box; a robot's marker plate


def _reach(body: tuple[float, float]) -> float:
    return math.hypot(*body) / 2


def random_scene(rng: np.random.Generator, layout: Sequence[MarkedObject],
                 world: tuple[float, float] = (950.0, 700.0), margin: float = 100.0) -> list[SceneObject]:
    """The layout's objects ("box" first, then robots) at random poses, not overlapping."""
    objs: list[SceneObject] = []
    for marker in layout:
        body = BOX_BODY if marker.name == "box" else ROBOT_BODY
        for _ in range(10_000):
            pose = (rng.uniform(margin, world[0] - margin), rng.uniform(margin, world[1] - margin),
                    rng.uniform(-math.pi, math.pi))
            if all(math.dist(pose[:2], o.pose[:2]) > _reach(body) + _reach(o.body) + 10 for o in objs):
                objs.append(SceneObject(marker, pose, body))
                break
        else:
            raise ValueError("random_scene: no room for every object")
    return objs


def blob_patches(camera: "Camera", objects: Sequence[SceneObject],
                 size: int = 6) -> dict[str, list[tuple[int, int, int, int]]]:
    """A ``size``-pixel square patch at every blob, by colour: what a user marks to calibrate."""
    regions: dict[str, list[tuple[int, int, int, int]]] = {}
    for o in objects:
        px = camera.blob_pixels(o)
        for part, colour in (("front", o.marker.front), ("back", o.marker.back)):
            x, y = px[part]
            regions.setdefault(colour, []).append((int(x) - size // 2, int(y) - size // 2, size, size))
    return regions


def sample_classes(camera: "Camera", objects: Sequence[SceneObject], frame: np.ndarray,
                   patch: int = 6, adaptive: bool = True) -> list[ColourClass]:
    """§5.4.2's off-line step on a synthetic frame, a patch at every blob: every colour sized
    from the data together (`calibrate_set`), or (``adaptive=False``) each alone, as before issue #20."""
    regions = blob_patches(camera, objects, patch)
    if adaptive:
        return calibrate_set(frame, regions)
    return [calibrate_alone(c, frame, r) for c, r in regions.items()]
