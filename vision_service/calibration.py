"""Calibration whose bands and gates follow the data (issue #20), for every colour at once.

§5.4.2 samples each colour off-line and keeps mean ± 1.2σ. On a clean patch σ is about
one hue unit, so that band holds only under the light it was sampled in: where the light
is dimmer the hue is noisier (hue noise grows as chroma, max − min, falls), and a colour
cast moves every hue by several units. Here each colour's band is

    half-width = k · σ / dim + shift + margin,   at most half the gap to the nearest colour − guard,

with σ the circular spread on the patches, ``dim`` the darkest fraction of the calibration
light the band must still hold in, and ``shift`` how far the colour's own hue moves under
the white-balance errors and exposures it must hold in (measured on its patch pixels: a
less saturated colour moves further). The gate is two-fold: saturation (grey has no stable hue) and chroma (a dark,
noisy grey has a high saturation but little chroma), both set from the data: saturation
from the markers, chroma above what the background shows. Each colour's blob area is
measured too, so blobs far smaller or larger than a marker are not taken for one.
"""

from __future__ import annotations

import logging
from typing import Mapping, Sequence

import cv2
import numpy as np

from vision_service.classes import ColourClass, Region
from vision_service.hue import band_lut, circular_stats, hue_distance, linear_stats
from vision_service.tuning import Tuning

__all__ = ["Tuning", "calibrate_set", "calibrate_alone"]

log = logging.getLogger(__name__)
_OPEN = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (3, 3))


def _patch_hues(image_bgr: np.ndarray, regions: Sequence[Region], s_min: int, v_min: int) -> np.ndarray:
    hsv = cv2.cvtColor(image_bgr, cv2.COLOR_BGR2HSV_FULL)
    hues = []
    for x, y, w, h in regions:
        if w <= 0 or h <= 0 or x < 0 or y < 0 or x + w > hsv.shape[1] or y + h > hsv.shape[0]:
            raise ValueError(f"region {(x, y, w, h)}: outside the {hsv.shape[1]}×{hsv.shape[0]} image")
        patch = hsv[y:y + h, x:x + w].reshape(-1, 3)
        keep = (patch[:, 1] >= s_min) & (patch[:, 2] >= v_min)
        hues.append(patch[keep, 0])
    out = np.concatenate(hues) if hues else np.zeros(0, np.uint8)
    if out.size == 0:
        raise ValueError("regions: no coloured pixels (all below the saturation/value gate)")
    return out


def calibrate_alone(name: str, image_bgr: np.ndarray, regions: Sequence[Region], *, k: float = 1.2, s_min: int = 60,
              v_min: int = 30) -> ColourClass:
    """A colour class from sample patches of one blob colour alone (§5.4.2's off-line sampling:
    circular mean and σ, the band k·σ at least ``min_width``, fixed gates), as before issue #20."""
    hues = _patch_hues(image_bgr, regions, s_min, v_min)
    mean, sigma = circular_stats(hues)
    lmean, lsigma = linear_stats(hues)
    x, y, w, h = regions[0]
    hsv = cv2.cvtColor(image_bgr, cv2.COLOR_BGR2HSV_FULL)
    cx, cy = x + w // 2, y + h // 2
    tpl = hsv[max(0, cy - 2):cy + 2, max(0, cx - 2):cx + 2, 0]
    if tpl.shape != (4, 4):
        raise ValueError(f"region {regions[0]}: too close to the edge for a 4×4 template")
    return ColourClass(name=name, mean=mean, sigma=sigma, k=k, s_min=s_min, v_min=v_min, linear_mean=lmean,
                       linear_sigma=lsigma, template=tuple(tuple(int(v) for v in row) for row in tpl))



def _pixels(hsv: np.ndarray, regions: Sequence[Region]) -> np.ndarray:
    h, w = hsv.shape[:2]
    out = []
    for x, y, rw, rh in regions:
        if rw <= 0 or rh <= 0 or x < 0 or y < 0 or x + rw > w or y + rh > h:
            raise ValueError(f"region {(x, y, rw, rh)}: outside the {w}×{h} image")
        out.append(hsv[y:y + rh, x:x + rw].reshape(-1, 3))
    return np.concatenate(out)


def _chroma(bgr: np.ndarray) -> np.ndarray:
    return (bgr.max(axis=2).astype(np.int16) - bgr.min(axis=2)).astype(np.uint8)


def _blob_area(hsv: np.ndarray, chroma: np.ndarray, c: ColourClass, regions: Sequence[Region]) -> float | None:
    """The median area of the blobs the patches sit in, as the tracker would see them."""
    inside = cv2.LUT(cv2.extractChannel(hsv, 0), band_lut(c.mean, c.half_width) * 255)
    gate = cv2.inRange(hsv, np.array([0, c.s_min, c.v_min], np.uint8), np.array([255, 255, 255], np.uint8))
    gate &= cv2.compare(chroma, c.c_min, cv2.CMP_GE)
    mask = cv2.morphologyEx(inside & gate, cv2.MORPH_OPEN, _OPEN)
    _, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    areas = []
    for x, y, w, h in regions:
        label = labels[y + h // 2, x + w // 2]
        if label:
            areas.append(float(stats[label, cv2.CC_STAT_AREA]))
    return float(np.median(areas)) if areas else None


def _cast_shift(image: np.ndarray, regions: Sequence[Region], mean: float, t: Tuning) -> float:
    """How far the colour's hue moves, at most, under the casts and exposures it must hold in:
    its patch pixels with blue and red scaled by 1 ± ``white_balance``, and light times
    1 ± ``exposure`` (over-exposure clips a channel, which moves hue too)."""
    pixels = np.concatenate([image[y:y + h, x:x + w].reshape(-1, 3) for x, y, w, h in regions]).astype(np.float32)
    worst = 0.0
    for wb in (-t.white_balance, 0.0, t.white_balance):
        for ex in (-t.exposure, 0.0, t.exposure):
            gains = np.array([1 + wb, 1.0, 1 - wb], np.float32) * (1 + ex)
            seen = np.clip(np.rint(pixels * gains), 0, 255).astype(np.uint8).reshape(-1, 1, 3)
            hues = cv2.cvtColor(seen, cv2.COLOR_BGR2HSV_FULL)[:, 0, 0]
            worst = max(worst, float(hue_distance(circular_stats(hues)[0], mean)))
    return worst


def calibrate_set(image: np.ndarray, regions: Mapping[str, Sequence[Region]], tuning: Tuning | None = None,
                  background: np.ndarray | None = None) -> list[ColourClass]:
    """Every colour's class from its patches in ``image``, bands sized against each other.
    ``background``: a boolean mask of the pixels that are not markers (default: every pixel
    that no colour's band and gate claims)."""
    t = tuning or Tuning()
    if not regions:
        raise ValueError("regions: give at least one colour's patches")
    hsv = cv2.cvtColor(image, cv2.COLOR_BGR2HSV_FULL)
    chroma = _chroma(image)
    loose = {name: calibrate_alone(name, image, rs, k=t.k, s_min=40, v_min=t.v_min) for name, rs in regions.items()}
    stats: dict[str, tuple[float, float]] = {}
    for name, rs in regions.items():
        px = _pixels(hsv, rs)
        keep = (px[:, 1] >= 40) & (px[:, 2] >= t.v_min)
        sat = px[keep, 1]
        ch = (sat.astype(np.float64) * px[keep, 2] / 255.0)
        stats[name] = (float(np.percentile(sat, 5)), float(np.percentile(ch, 5)))
    s_min = t.s_min if t.s_min is not None else int(np.clip(0.45 * min(s for s, _ in stats.values()), 40, 90))
    if background is None:
        claimed = np.zeros(hsv.shape[:2], bool)
        for c in loose.values():
            claimed |= (hue_distance(hsv[..., 0], c.mean) <= t.max_width) & (hsv[..., 1] >= s_min)
        background = ~claimed
    if not background.any():
        raise ValueError("image: no background left once the marker colours are taken out")
    reference = tuple(float(v) for v in np.median(image[background & (hsv[..., 1] < s_min)].reshape(-1, 3), axis=0)) \
        if (background & (hsv[..., 1] < s_min)).any() else None
    if t.c_min is not None:
        c_min = t.c_min
    else:
        grey = background & (hsv[..., 1] < s_min)  # markers not calibrated here are not background
        floor = float(np.percentile(chroma[grey], 99.5)) if grey.any() else 0.0
        weakest = min(ch for _, ch in stats.values())
        c_min = int(np.clip(max(12.0, 1.3 * floor), 0, 0.5 * t.dim * weakest if weakest > 0 else 255))
    out = []
    for name, c in loose.items():
        others = [o.mean for n, o in loose.items() if n != name]
        limit = min((float(hue_distance(c.mean, m)) for m in others), default=2 * t.max_width) / 2 - t.guard
        shift = _cast_shift(image, regions[name], c.mean, t)
        wanted = t.k * c.sigma / t.dim + shift + t.cast
        band = max(t.min_width, min(wanted, t.max_width, limit))
        if shift + 1.0 > band:
            log.warning("%s: a %.0f %% white-balance or %.0f %% exposure error moves its hue %.0f units, more than "
                        "its band (±%.0f, between its neighbours) holds: paint it more saturated, or use fewer "
                        "colours", name, 100 * t.white_balance, 100 * t.exposure, shift, band)
        if limit < t.min_width:
            raise ValueError(f"{name}: its hue ({c.mean:.0f}) is too close to another colour's to tell them apart")
        cls = c.model_copy(update={"band": band, "s_min": s_min, "v_min": t.v_min, "c_min": c_min,
                                   "floor": reference if t.balance else None,
                                   "area_range": t.area_range})
        out.append(cls.model_copy(update={"area": _blob_area(hsv, chroma, cls, regions[name])}))
    return out
