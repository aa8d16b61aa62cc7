"""Colour-blob tracking (thesis §5.2–5.4).

``method="ours"`` (the default): one pass classifies every pixel into every colour class
at once (CMVision's idea: a hue lookup table with one bit per class, AND-ed with a
saturation/value gate, and a chroma gate when calibrated), circular hue bands, a 3×3
opening, connected components for centroid and area, and the 4×4 hue template checked
only near each candidate blob. With a calibrated blob area (`vision_service.calibration`),
the fragments a dim, noisy region breaks one blob into are joined, a blob far smaller or
larger than a marker is refused, and one partly hidden (occluded, or cut by the frame's
border) is centred on the circle that encloses what is left of it.

``method="thesis"``: as written: hue only, a plain mean ± 1.2σ band per colour, and the
4×4 hue template searched over the whole frame (vision_style.md §A2 measured its faults:
red's band breaks at the wrap, grey pixels take random hues).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import cv2
import numpy as np

from vision_service.classes import ColourClass
from vision_service.hue import hue_distance

__all__ = ["Blob", "Tracker"]

_OPEN = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (3, 3))
MAX_CLASSES = 16
_LEAST_PIECE = 4  # pixels: a fragment smaller than this is noise


def _class_lut(classes: Sequence[ColourClass], dtype: type) -> np.ndarray:
    """Each hue level's class bit: a hue in two bands (colours calibrated one by one may
    overlap) goes to the colour whose mean is nearer, in units of its band."""
    levels = np.arange(256, dtype=np.float64)
    reach = np.stack([hue_distance(levels, c.mean) / max(c.half_width, 1e-9) for c in classes])
    inside = reach <= 1.0
    best = np.where(inside, reach, np.inf).argmin(axis=0)
    lut = np.zeros(256, dtype)
    for bit in range(len(classes)):
        lut[(best == bit) & inside[bit]] |= dtype(1 << bit)
    return lut


def _segment_offset(fraction: float, radius: float) -> float:
    """How far the centroid of what is left of a disc of ``radius``, cut by a straight line
    (an occluder's edge, the frame's border) to ``fraction`` of its area, lies from its centre:
    the circular segment's centroid, 4R·sin³(φ/2) / 3(φ − sin φ), φ its central angle."""
    lo, hi = 1e-6, 2 * math.pi - 1e-6
    for _ in range(40):  # area fraction (φ − sin φ)/2π rises with φ: bisect
        mid = (lo + hi) / 2
        if (mid - math.sin(mid)) / (2 * math.pi) < fraction:
            lo = mid
        else:
            hi = mid
    phi = (lo + hi) / 2
    return radius * 4 * math.sin(phi / 2) ** 3 / (3 * (phi - math.sin(phi)))


def _cut_disc_centre(strict: tuple[np.ndarray, np.ndarray], centroid: tuple[float, float], fraction: float,
                     radius: float) -> tuple[float, float]:
    """The centre of a disc of which only ``fraction`` is seen, its centroid at ``centroid``:
    along the remnant's short axis toward the cut (the nearer edge along it), by the segment's
    centroid offset. The axis and the cut's side come from the strictly gated pixels (a loose
    gate admits stray pixels, and one beyond the cut would turn it round), by robust extents."""
    xs, ys = strict
    mx, my = float(xs.mean()), float(ys.mean())
    dx, dy = xs - mx, ys - my
    cov = np.array([[np.mean(dx * dx), np.mean(dx * dy)], [np.mean(dx * dy), np.mean(dy * dy)]])
    vals, vecs = np.linalg.eigh(cov)
    if vals[0] > 0.8 * vals[1]:  # round: a whole blob seen smaller (dim, far), not a cut one
        return centroid
    ux, uy = vecs[:, 0]  # the short axis: across the cut
    lo, hi = np.percentile(dx * ux + dy * uy, [3, 97])
    if hi > -lo:  # the cut is the nearer edge: point at it
        ux, uy = -ux, -uy
    shift = _segment_offset(min(max(fraction, 0.05), 0.999), radius)
    return centroid[0] + shift * ux, centroid[1] + shift * uy


def _joined(pieces: list[tuple[np.ndarray, np.ndarray]], area: float | None) -> list[tuple[np.ndarray, np.ndarray]]:
    """Fragments of one blob as one: with a calibrated area, a piece much smaller than a marker
    joins a neighbour within a marker's diameter while together they are no larger than one."""
    if area is None or not 2 <= len(pieces) <= 64:  # more pieces than that is noise, not fragments
        return pieces
    reach = 2.0 * (area / np.pi) ** 0.5
    groups = [[xs, ys] for xs, ys in pieces]
    merged = True
    while merged:
        merged = False
        centres = [(float(g[0].mean()), float(g[1].mean()), len(g[0])) for g in groups]
        for i in range(len(groups)):
            for j in range(i + 1, len(groups)):
                (xi, yi, ni), (xj, yj, nj) = centres[i], centres[j]
                if min(ni, nj) < 0.7 * area and ni + nj <= 1.3 * area and math.hypot(xi - xj, yi - yj) <= reach:
                    groups[i] = [np.concatenate([groups[i][0], groups[j][0]]),
                                 np.concatenate([groups[i][1], groups[j][1]])]
                    del groups[j]
                    merged = True
                    break
            if merged:
                break
    return [(g[0], g[1]) for g in groups]


@dataclass(frozen=True)
class Blob:
    colour: str
    x: float  # centroid, pixels
    y: float
    area: int
    score: float  # template match: mean squared hue difference per pixel (lower is better)
    size: float = 1.0  # area over the calibrated marker's (1 when uncalibrated)


class Tracker:
    def __init__(self, classes: Sequence[ColourClass], method: str = "ours", min_area: int = 12,
                 max_template_error: float = 400.0) -> None:
        if method not in ("ours", "thesis"):
            raise ValueError(f"method: 'ours' or 'thesis', not {method!r}")
        if not classes or len(classes) > MAX_CLASSES:
            raise ValueError(f"classes: between 1 and {MAX_CLASSES} colour classes (one bit each)")
        if len({c.name for c in classes}) != len(classes):
            raise ValueError("classes: colour names must be distinct")
        self.classes, self.method = list(classes), method
        self.min_area, self.max_template_error = min_area, max_template_error
        self._wide = len(self.classes) > 8  # 16-bit class masks
        self._lut = _class_lut(self.classes, np.uint16 if self._wide else np.uint8)
        self._gate_lo = np.array([0, min(c.s_min for c in classes), min(c.v_min for c in classes)], np.uint8)
        self._gate_hi = np.array([255, 255, 255], np.uint8)
        self._c_min = min(c.c_min for c in classes)
        floors = np.array([c.floor for c in classes if c.floor is not None], np.float64).reshape(-1, 3)
        # classes calibrated on one frame agree on its background (one by one, to within a few levels)
        agree = len(floors) > 0 and float(np.ptp(floors, axis=0).max()) < 4.0
        self._floor = floors.mean(axis=0) if agree and method == "ours" else None
        # templates on hue rotated so each class's mean sits at 128: SQDIFF is then right across red's wrap
        self._shift = [np.uint8(int(round(128 - c.mean)) % 256) for c in self.classes]
        self._templates = [((np.array(c.template, np.int32) + int(s)) % 256).astype(np.uint8)
                           for c, s in zip(self.classes, self._shift)]

    def detect(self, frame_bgr: np.ndarray) -> dict[str, list[Blob]]:
        if frame_bgr.ndim != 3 or frame_bgr.shape[2] != 3 or frame_bgr.dtype != np.uint8:
            raise ValueError(f"frame: expected an 8-bit BGR image, got {frame_bgr.dtype} {frame_bgr.shape}")
        if self._floor is not None:
            frame_bgr = self._balanced(frame_bgr)
        hsv = cv2.cvtColor(frame_bgr, cv2.COLOR_BGR2HSV_FULL)
        hue = cv2.extractChannel(hsv, 0)
        return self._ours(hsv, hue) if self.method == "ours" else self._thesis(hue)

    def _balanced(self, frame: np.ndarray) -> np.ndarray:
        """The frame with its colour cast taken out: the greys of a sparse grid (mostly floor)
        brought back to the calibration background's chromaticity, brightness left alone (grey
        world, anchored to the calibration frame)."""
        sample = frame[::12, ::12].reshape(-1, 3).astype(np.int16)
        hi, lo = sample.max(axis=1), sample.min(axis=1)
        grey = (hi - lo < 0.3 * hi) & (hi > 24)
        if grey.sum() < 50:
            return frame  # too little floor in view to tell a cast
        seen = np.median(sample[grey], axis=0)
        gains = (self._floor / self._floor.mean()) / (seen / max(seen.mean(), 1e-6))
        if np.abs(gains - 1).max() < 0.015:
            return frame
        lut = np.clip(np.rint(np.arange(256, dtype=np.float64)[:, None] * gains[None, :]), 0, 255)
        return cv2.LUT(frame, lut.astype(np.uint8).reshape(256, 1, 3))

    def classify(self, frame_bgr: np.ndarray) -> np.ndarray:
        """Every pixel's colour classes at once, one bit per class (0: none), S/V-gated."""
        hsv = cv2.cvtColor(frame_bgr, cv2.COLOR_BGR2HSV_FULL)
        return self._bits(hsv, cv2.extractChannel(hsv, 0))

    def _bits(self, hsv: np.ndarray, hue: np.ndarray) -> np.ndarray:
        gate = cv2.inRange(hsv, self._gate_lo, self._gate_hi)
        if self._c_min > 0:  # chroma = S·V/255 = max − min: a dark, noisy grey has little of it
            chroma = cv2.multiply(cv2.extractChannel(hsv, 1), cv2.extractChannel(hsv, 2), scale=1 / 255)
            gate = cv2.bitwise_and(gate, cv2.compare(chroma, self._c_min, cv2.CMP_GE))
        if self._wide:
            gate = gate.astype(np.uint16) * 257
        return cv2.bitwise_and(cv2.LUT(hue, self._lut), gate)

    def _ours(self, hsv: np.ndarray, hue: np.ndarray) -> dict[str, list[Blob]]:
        bits = self._bits(hsv, hue)
        mask = cv2.morphologyEx(cv2.compare(bits, 0, cv2.CMP_GT), cv2.MORPH_OPEN, _OPEN)
        # one pass for every colour at once: the outer contours of the mask are its components (a
        # tenth of a labelling's cost on a frame of a few blobs); a component where blobs of
        # different colours touch (a robot's marker against the box's) is split by class inside it
        contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        pieces: list[list[tuple[np.ndarray, np.ndarray]]] = [[] for _ in self.classes]
        n_classes = len(self.classes)
        least = min(self.min_area, _LEAST_PIECE)
        for contour in contours:
            x, y, w, h = cv2.boundingRect(contour)
            if w * h < least:
                continue
            filled = np.zeros((h, w), np.uint8)
            cv2.drawContours(filled, [contour], 0, 1, -1, offset=(-x, -y))
            sub_bits = bits[y:y + h, x:x + w]
            mine = (filled > 0) & (mask[y:y + h, x:x + w] > 0)
            counts = np.bincount(sub_bits[mine], minlength=1 << n_classes)
            for bit in range(n_classes):
                if counts[1 << bit] >= least:
                    ys, xs = np.nonzero(mine & (sub_bits == (1 << bit)))
                    pieces[bit].append((xs + x, ys + y))
        out: dict[str, list[Blob]] = {c.name: [] for c in self.classes}
        for bit, found in enumerate(pieces):
            for xs, ys in _joined(found, self.classes[bit].area):
                if len(xs) >= self.min_area or self.classes[bit].area is not None:
                    blob = self._measured(hue, bit, (xs, ys), self._grown(hsv, hue, bit, xs, ys))
                    if blob is not None:
                        out[self.classes[bit].name].append(blob)
        return out

    def _grown(self, hsv: np.ndarray, hue: np.ndarray, bit: int, xs: np.ndarray,
               ys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A calibrated blob's pixels again under gates half as strict, round the pixels the strict
        ones found (hysteresis, as Canny's edges): in dim light a blob's rim falls below the gate on
        its darker side first, which would pull its centre toward the light."""
        c = self.classes[bit]
        if c.area is None or c.c_min == 0 or len(xs) >= 0.9 * c.area:  # whole already: nothing to grow
            return xs, ys
        h, w = hue.shape
        x0, y0 = max(0, int(xs.min()) - 3), max(0, int(ys.min()) - 3)
        x1, y1 = min(w, int(xs.max()) + 4), min(h, int(ys.max()) + 4)
        roi = hsv[y0:y1, x0:x1]
        s_ch, v_ch = roi[..., 1].astype(np.uint16), roi[..., 2].astype(np.uint16)
        loose = ((self._lut[hue[y0:y1, x0:x1]] >> bit) & 1).astype(bool)
        loose &= (s_ch >= c.s_min * 0.6) & (v_ch >= c.v_min) & (s_ch * v_ch >= c.c_min * 0.5 * 255)
        # no further than a marker's rim from the strict centre: not into the body that carries it
        gy, gx = np.ogrid[y0:y1, x0:x1]
        reach = (c.area / math.pi) ** 0.5 + 1.5
        loose &= (gx - xs.mean()) ** 2 + (gy - ys.mean()) ** 2 <= reach * reach
        loose[ys - y0, xs - x0] = True
        gy, gx = np.nonzero(loose)
        return gx + x0, gy + y0

    def _measured(self, hue: np.ndarray, bit: int, strict: tuple[np.ndarray, np.ndarray],
                  grown: tuple[np.ndarray, np.ndarray]) -> Blob | None:
        """A class's pixels of one blob (image coordinates: those that passed the strict gates,
        and those grown round them) as a blob: refused if far from the calibrated size, centred
        on its disc if part of it is hidden."""
        c = self.classes[bit]
        xs, ys = grown
        n_px, cx, cy = int(len(xs)), float(xs.mean()), float(ys.mean())
        size = 1.0
        if c.area is not None:
            lo, hi = c.area_range
            if not lo * c.area <= len(strict[0]) <= hi * c.area:  # the strict count: growing inflates a small disc
                return None
            size = n_px / c.area
            if n_px < 0.85 * c.area:  # partly hidden: the centroid is pulled off the marker's centre
                cx, cy = _cut_disc_centre(strict, (cx, cy), n_px / c.area, (c.area / math.pi) ** 0.5)
        return self._confirm(hue, bit, cx, cy, n_px, size)

    def _confirm(self, hue: np.ndarray, bit: int, cx: float, cy: float, area: int, size: float = 1.0) -> Blob | None:
        """The 4×4 hue template searched only in a small window round the candidate."""
        h, w = hue.shape
        x0, y0 = max(0, int(cx) - 6), max(0, int(cy) - 6)
        x1, y1 = min(w, int(cx) + 7), min(h, int(cy) + 7)
        if x1 - x0 < 4 or y1 - y0 < 4:
            return None
        roi = hue[y0:y1, x0:x1] + self._shift[bit]  # uint8 arithmetic wraps, as hue does
        score = float(cv2.minMaxLoc(cv2.matchTemplate(roi, self._templates[bit], cv2.TM_SQDIFF))[0]) / 16.0
        return Blob(self.classes[bit].name, cx, cy, area, score, size) if score <= self.max_template_error else None

    def _thesis(self, hue: np.ndarray) -> dict[str, list[Blob]]:
        out: dict[str, list[Blob]] = {}
        for bit, c in enumerate(self.classes):
            half = c.k * c.linear_sigma
            lo, hi = max(0.0, c.linear_mean - half), min(255.0, c.linear_mean + half)
            mask = cv2.inRange(hue, np.array([int(lo)], np.uint8), np.array([int(hi)], np.uint8))
            out[c.name] = self._blobs(mask, hue, bit)
        return out

    def _blobs(self, mask: np.ndarray, hue: np.ndarray, bit: int) -> list[Blob]:
        """The thesis's per-colour blobs, confirmed against the template searched over the whole frame."""
        n, _, stats, centroids = cv2.connectedComponentsWithStats(mask, connectivity=8)
        full = cv2.matchTemplate(hue + self._shift[bit], self._templates[bit], cv2.TM_SQDIFF) / 16.0
        blobs = []
        h, w = hue.shape
        for i in range(1, n):
            area = int(stats[i, cv2.CC_STAT_AREA])
            if area < self.min_area:
                continue
            cx, cy = float(centroids[i, 0]), float(centroids[i, 1])
            x0, y0 = max(0, int(cx) - 6), max(0, int(cy) - 6)
            x1, y1 = min(w - 3, int(cx) + 4), min(h - 3, int(cy) + 4)
            if x1 <= x0 or y1 <= y0:
                continue
            score = float(full[y0:y1, x0:x1].min())
            if score <= self.max_template_error:
                blobs.append(Blob(self.classes[bit].name, cx, cy, area, score))
        return blobs
