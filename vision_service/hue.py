"""Hue statistics on OpenCV's full-range hue (``COLOR_BGR2HSV_FULL``: 0..255 for 0..360°).

Hue is an angle: a plain mean and σ break where red wraps through 0 (vision_style.md §A2:
hues {250…6} give a mean of 110 and σ of 123), so the default statistics are circular.
The thesis's plain statistics (§5.4.2) are kept for the method as written."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["circular_stats", "linear_stats", "hue_distance", "band_lut", "FULL"]

FULL = 256  # hue levels of COLOR_BGR2HSV_FULL


def circular_stats(hues: np.ndarray) -> tuple[float, float]:
    """(mean, σ) of hues as angles, in hue units: the mean of the unit vectors, and the
    circular standard deviation √(−2 ln R)."""
    a = np.asarray(hues, dtype=np.float64).ravel() * (2 * math.pi / FULL)
    if a.size == 0:
        raise ValueError("hues: no samples")
    c, s = float(np.cos(a).mean()), float(np.sin(a).mean())
    r = min(1.0, math.hypot(c, s))
    mean = (math.atan2(s, c) % (2 * math.pi)) * FULL / (2 * math.pi)
    sigma = math.sqrt(max(0.0, -2.0 * math.log(max(r, 1e-12)))) * FULL / (2 * math.pi)
    return mean % FULL, sigma


def linear_stats(hues: np.ndarray) -> tuple[float, float]:
    """The thesis's mean and σ of hue, as if hue were a line (wrong across red's wrap)."""
    h = np.asarray(hues, dtype=np.float64).ravel()
    if h.size == 0:
        raise ValueError("hues: no samples")
    return float(h.mean()), float(h.std())


def hue_distance(a: np.ndarray | float, b: float) -> np.ndarray:
    """Shortest distance round the hue circle."""
    d = np.abs(np.asarray(a, dtype=np.float64) - b) % FULL
    return np.minimum(d, FULL - d)


def band_lut(mean: float, half_width: float, circular: bool = True) -> np.ndarray:
    """A 256-entry uint8 table: 1 for hues within ``half_width`` of ``mean``."""
    levels = np.arange(FULL, dtype=np.float64)
    if circular:
        inside = hue_distance(levels, mean) <= half_width
    else:
        inside = np.abs(levels - mean) <= half_width
    return inside.astype(np.uint8)
