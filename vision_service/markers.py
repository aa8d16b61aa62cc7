"""Pose reconstruction from blob pairs (thesis §5.4): every tracked object carries a front
and a back blob a known distance apart. Blobs are taken to the floor through the camera's
homography; a pair counts only if its spacing matches the object's (the domain knowledge
that rejects false blobs); the pose is the pair's midpoint and the back→front heading."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from vision_service.camera import FloorCamera
from vision_service.tracker import Blob

__all__ = ["MarkedObject", "PoseEstimate", "reconstruct", "default_layout"]


@dataclass(frozen=True)
class MarkedObject:
    name: str  # "box", "robot/0", …
    front: str  # colour names
    back: str
    spacing: float  # world units between the blob centres
    tolerance: float = 0.2  # accepted relative spacing error


@dataclass(frozen=True)
class PoseEstimate:
    name: str
    x: float
    y: float
    theta: float
    confidence: float  # 1 − relative spacing error / tolerance, in (0, 1]


def default_layout(n_robots: int = 3) -> list[MarkedObject]:
    """The synthetic world's markers: the box red→yellow; robot i its own front colour, blue behind."""
    fronts = ["green", "cyan", "magenta", "orange", "violet", "lime"]
    if n_robots > len(fronts):
        raise ValueError(f"n_robots: at most {len(fronts)} distinguishable robots")
    return [MarkedObject("box", "red", "yellow", 50.0)] + [
        MarkedObject(f"robot/{i}", fronts[i], "blue", 30.0) for i in range(n_robots)]


def reconstruct(blobs: dict[str, list[Blob]], layout: Sequence[MarkedObject], camera: FloorCamera) -> list[PoseEstimate]:
    """One pose per object whose blob pair is found with the right spacing; a back colour
    shared by several objects is given to the best-matching pair first."""
    world = {c: [tuple(camera.to_world([(b.x, b.y)])[0]) for b in bs] for c, bs in blobs.items()}
    candidates = []
    for obj in layout:
        for fi, f in enumerate(world.get(obj.front, [])):
            for bi, b in enumerate(world.get(obj.back, [])):
                d = math.dist(f, b)
                err = abs(d - obj.spacing) / obj.spacing
                if err <= obj.tolerance:
                    # of pairs that both fit the spacing, the one of marker-sized blobs first
                    odd = abs(math.log(blobs[obj.front][fi].size)) + abs(math.log(blobs[obj.back][bi].size))
                    candidates.append((err / obj.tolerance + 0.5 * odd, err, obj, fi, bi, f, b))
    candidates.sort(key=lambda c: c[0])
    used_front: set[tuple[str, int]] = set()
    used_back: set[tuple[str, int]] = set()
    done: set[str] = set()
    out = []
    for _, err, obj, fi, bi, f, b in candidates:
        if obj.name in done or (obj.front, fi) in used_front or (obj.back, bi) in used_back:
            continue
        done.add(obj.name)
        used_front.add((obj.front, fi))
        used_back.add((obj.back, bi))
        out.append(PoseEstimate(obj.name, (f[0] + b[0]) / 2, (f[1] + b[1]) / 2, math.atan2(f[1] - b[1], f[0] - b[0]),
                                1.0 - err / obj.tolerance))
    return sorted(out, key=lambda p: p.name)
