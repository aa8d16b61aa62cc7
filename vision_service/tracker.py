"""Colour-blob tracking (thesis §5.2–5.4).

``method="ours"`` (the default): one pass classifies every pixel into every colour class
at once (CMVision's idea: a hue lookup table with one bit per class, AND-ed with a
saturation/value gate), circular hue bands, a 3×3 opening, connected components for
centroid and area, and the 4×4 hue template checked only near each candidate blob.

``method="thesis"``: as written: hue only, a plain mean ± 1.2σ band per colour, and the
4×4 hue template searched over the whole frame (vision_style.md §A2 measured its faults:
red's band breaks at the wrap, grey pixels take random hues).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import cv2
import numpy as np

from vision_service.colours import ColourClass
from vision_service.hue import band_lut

__all__ = ["Blob", "Tracker"]

_OPEN = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (3, 3))


@dataclass(frozen=True)
class Blob:
    colour: str
    x: float  # centroid, pixels
    y: float
    area: int
    score: float  # template match: mean squared hue difference per pixel (lower is better)


class Tracker:
    def __init__(self, classes: Sequence[ColourClass], method: str = "ours", min_area: int = 12,
                 max_template_error: float = 400.0) -> None:
        if method not in ("ours", "thesis"):
            raise ValueError(f"method: 'ours' or 'thesis', not {method!r}")
        if not classes or len(classes) > 8:
            raise ValueError("classes: between 1 and 8 colour classes (one bit each)")
        if len({c.name for c in classes}) != len(classes):
            raise ValueError("classes: colour names must be distinct")
        self.classes, self.method = list(classes), method
        self.min_area, self.max_template_error = min_area, max_template_error
        lut = np.zeros(256, np.uint8)
        for bit, c in enumerate(self.classes):
            lut |= band_lut(c.mean, c.half_width) << bit
        self._lut = lut
        self._gate_lo = np.array([0, min(c.s_min for c in classes), min(c.v_min for c in classes)], np.uint8)
        self._gate_hi = np.array([255, 255, 255], np.uint8)
        # templates on hue rotated so each class's mean sits at 128: SQDIFF is then right across red's wrap
        self._shift = [np.uint8(int(round(128 - c.mean)) % 256) for c in self.classes]
        self._templates = [((np.array(c.template, np.int32) + int(s)) % 256).astype(np.uint8)
                           for c, s in zip(self.classes, self._shift)]

    def detect(self, frame_bgr: np.ndarray) -> dict[str, list[Blob]]:
        if frame_bgr.ndim != 3 or frame_bgr.shape[2] != 3 or frame_bgr.dtype != np.uint8:
            raise ValueError(f"frame: expected an 8-bit BGR image, got {frame_bgr.dtype} {frame_bgr.shape}")
        hsv = cv2.cvtColor(frame_bgr, cv2.COLOR_BGR2HSV_FULL)
        hue = cv2.extractChannel(hsv, 0)
        return self._ours(hsv, hue) if self.method == "ours" else self._thesis(hue)

    def classify(self, frame_bgr: np.ndarray) -> np.ndarray:
        """Every pixel's colour classes at once, one bit per class (0: none), S/V-gated."""
        hsv = cv2.cvtColor(frame_bgr, cv2.COLOR_BGR2HSV_FULL)
        return self._bits(hsv, cv2.extractChannel(hsv, 0))

    def _bits(self, hsv: np.ndarray, hue: np.ndarray) -> np.ndarray:
        return cv2.bitwise_and(cv2.LUT(hue, self._lut), cv2.inRange(hsv, self._gate_lo, self._gate_hi))

    def _ours(self, hsv: np.ndarray, hue: np.ndarray) -> dict[str, list[Blob]]:
        bits = self._bits(hsv, hue)
        mask = cv2.morphologyEx(cv2.compare(bits, 0, cv2.CMP_GT), cv2.MORPH_OPEN, _OPEN)
        # one labelling for every colour at once; a component where blobs of different colours
        # touch (a robot's marker against the box's) is split by class inside its bounding box
        n, labels, stats, centroids = cv2.connectedComponentsWithStats(mask, connectivity=8)
        out: dict[str, list[Blob]] = {c.name: [] for c in self.classes}
        for i in range(1, n):
            area = int(stats[i, cv2.CC_STAT_AREA])
            if area < self.min_area:
                continue
            x, y = int(stats[i, cv2.CC_STAT_LEFT]), int(stats[i, cv2.CC_STAT_TOP])
            w, h = int(stats[i, cv2.CC_STAT_WIDTH]), int(stats[i, cv2.CC_STAT_HEIGHT])
            sub_bits = bits[y:y + h, x:x + w]
            mine = labels[y:y + h, x:x + w] == i
            counts = np.bincount(sub_bits[mine], minlength=256)
            present = [b for b in range(len(self.classes)) if counts[1 << b] >= self.min_area]
            for bit in present:
                if len(present) == 1:
                    cx, cy, n_px = float(centroids[i, 0]), float(centroids[i, 1]), area
                else:
                    ys, xs = np.nonzero(mine & (sub_bits == (1 << bit)))
                    cx, cy, n_px = x + float(xs.mean()), y + float(ys.mean()), int(len(xs))
                blob = self._confirm(hue, bit, cx, cy, n_px)
                if blob is not None:
                    out[self.classes[bit].name].append(blob)
        return out

    def _confirm(self, hue: np.ndarray, bit: int, cx: float, cy: float, area: int) -> Blob | None:
        """The 4×4 hue template searched only in a small window round the candidate."""
        h, w = hue.shape
        x0, y0 = max(0, int(cx) - 6), max(0, int(cy) - 6)
        x1, y1 = min(w, int(cx) + 7), min(h, int(cy) + 7)
        if x1 - x0 < 4 or y1 - y0 < 4:
            return None
        roi = hue[y0:y1, x0:x1] + self._shift[bit]  # uint8 arithmetic wraps, as hue does
        score = float(cv2.minMaxLoc(cv2.matchTemplate(roi, self._templates[bit], cv2.TM_SQDIFF))[0]) / 16.0
        return Blob(self.classes[bit].name, cx, cy, area, score) if score <= self.max_template_error else None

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
