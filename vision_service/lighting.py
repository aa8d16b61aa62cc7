"""What a real room and a real camera do to a frame, as knobs: an illumination gradient,
shadow bands, exposure, white balance, JPEG, focus blur and motion blur (Chapter 5's
"uneven illumination"). Pure functions of a BGR frame, so the tracker can be tested
under each condition, and under all of them together, against exact ground truth."""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

__all__ = ["Lighting", "apply", "gradient", "shadow_band", "exposure", "white_balance", "jpeg", "blur",
           "motion_blur"]


def _scaled(frame: np.ndarray, gain: np.ndarray | float) -> np.ndarray:
    return np.clip(np.rint(frame.astype(np.float32) * gain), 0, 255).astype(np.uint8)


def gradient(frame: np.ndarray, ratio: float, angle: float = 0.0) -> np.ndarray:
    """Light falling off ``ratio``:1 across the frame along ``angle`` (radians, 0: brightest at the right)."""
    if ratio < 1:
        raise ValueError(f"ratio: must be >= 1, got {ratio}")
    h, w = frame.shape[:2]
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    t = (xx - w / 2) * math.cos(angle) - (yy - h / 2) * math.sin(angle)
    t = (t - t.min()) / max(float(t.max() - t.min()), 1e-6)
    return _scaled(frame, (1.0 / ratio + (1.0 - 1.0 / ratio) * t)[..., None])


def shadow_band(frame: np.ndarray, factor: float, centre: float = 0.5, width: float = 0.25,
                softness: float = 0.03) -> np.ndarray:
    """A vertical band of shadow: light times ``factor`` over ``width`` of the frame round
    ``centre`` (fractions of its width), with soft edges."""
    if not 0 < factor <= 1:
        raise ValueError(f"factor: must be in (0, 1], got {factor}")
    w = frame.shape[1]
    x = np.arange(w, dtype=np.float32) / w
    inside = np.clip((width / 2 - np.abs(x - centre)) / max(softness, 1e-6) + 0.5, 0.0, 1.0)
    return _scaled(frame, (1.0 - (1.0 - factor) * inside)[None, :, None])


def exposure(frame: np.ndarray, change: float) -> np.ndarray:
    """Over- or under-exposed: every channel times ``1 + change`` (−0.4: 40 % darker), clipped."""
    if change <= -1:
        raise ValueError(f"change: must be > -1, got {change}")
    return _scaled(frame, 1.0 + change)


def white_balance(frame: np.ndarray, shift: float) -> np.ndarray:
    """A colour cast: blue times ``1 + shift``, red times ``1 − shift`` (+0.1: 10 % too cold)."""
    if not -1 < shift < 1:
        raise ValueError(f"shift: must be in (-1, 1), got {shift}")
    return _scaled(frame, np.array([1.0 + shift, 1.0, 1.0 - shift], np.float32))


def jpeg(frame: np.ndarray, quality: int) -> np.ndarray:
    """Through a JPEG encoder at ``quality`` (1–100) and back, as an IP camera sends it."""
    ok, data = cv2.imencode(".jpg", frame, [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise ValueError(f"quality {quality}: OpenCV could not encode a JPEG")
    return cv2.imdecode(data, cv2.IMREAD_COLOR)


def blur(frame: np.ndarray, sigma: float) -> np.ndarray:
    """Out of focus: a Gaussian of ``sigma`` pixels."""
    return cv2.GaussianBlur(frame, (0, 0), sigma) if sigma > 0 else frame


def motion_blur(frame: np.ndarray, length: int, angle: float = 0.0) -> np.ndarray:
    """Moving during the exposure: a line kernel ``length`` pixels long along ``angle`` (radians)."""
    if length <= 1:
        return frame
    k = np.zeros((length, length), np.float32)
    c = (length - 1) / 2
    for i in range(length):
        t = i - c
        x, y = int(round(c + t * math.cos(angle))), int(round(c - t * math.sin(angle)))
        k[y, x] = 1.0
    return cv2.filter2D(frame, -1, k / k.sum())


@dataclass(frozen=True)
class Lighting:
    """A room and camera condition; the defaults change nothing."""

    gradient: float = 1.0
    gradient_angle: float = 0.0
    shadow: float = 1.0  # the shadow band's light factor (1: no band)
    shadow_centre: float = 0.5
    shadow_width: float = 0.3
    exposure: float = 0.0
    white_balance: float = 0.0
    blur: float = 0.0
    motion: int = 0
    motion_angle: float = 0.0
    jpeg: int = 0  # quality; 0: no JPEG


def apply(frame: np.ndarray, lit: Lighting) -> np.ndarray:
    """``frame`` under ``lit``: light first (gradient, shadow, exposure, cast), then the lens and
    the encoder (blur, motion, JPEG), as they come in a camera."""
    out = frame
    if lit.gradient != 1.0:
        out = gradient(out, lit.gradient, lit.gradient_angle)
    if lit.shadow != 1.0:
        out = shadow_band(out, lit.shadow, lit.shadow_centre, lit.shadow_width)
    if lit.exposure:
        out = exposure(out, lit.exposure)
    if lit.white_balance:
        out = white_balance(out, lit.white_balance)
    out = blur(out, lit.blur)
    out = motion_blur(out, lit.motion, lit.motion_angle)
    if lit.jpeg:
        out = jpeg(out, lit.jpeg)
    return out
