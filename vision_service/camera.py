"""Camera-to-world calibration of the floor plane: a homography fitted to four or more
known floor points (where the thesis says only that "the transformation is
straightforward", §5.4)."""

from __future__ import annotations

from typing import Sequence

import json
import os
import tempfile
from pathlib import Path

import cv2
import numpy as np

__all__ = ["FloorCamera"]


class FloorCamera:
    def __init__(self, world_to_pixel: np.ndarray) -> None:
        H = np.asarray(world_to_pixel, dtype=np.float64)
        if H.shape != (3, 3) or abs(np.linalg.det(H)) < 1e-12:
            raise ValueError("world_to_pixel: an invertible 3×3 homography")
        self.H = H / H[2, 2]
        self.H_inv = np.linalg.inv(self.H)

    @classmethod
    def fit(cls, pixels: Sequence[Sequence[float]], world: Sequence[Sequence[float]]) -> "FloorCamera":
        """From ≥ 4 floor points seen at ``pixels`` whose world positions are ``world``."""
        px, wd = np.asarray(pixels, np.float64).reshape(-1, 2), np.asarray(world, np.float64).reshape(-1, 2)
        if len(px) < 4 or len(px) != len(wd):
            raise ValueError(f"calibration: at least 4 point pairs, got {len(px)} pixels and {len(wd)} world points")
        H, _ = cv2.findHomography(wd, px, 0)
        if H is None:
            raise ValueError("calibration: the points are degenerate (three or more in a line?)")
        return cls(H)

    @staticmethod
    def _apply(H: np.ndarray, pts: np.ndarray) -> np.ndarray:
        p = np.asarray(pts, np.float64).reshape(-1, 2)
        q = np.c_[p, np.ones(len(p))] @ H.T
        return q[:, :2] / q[:, 2:3]

    def to_pixel(self, world: Sequence[Sequence[float]] | np.ndarray) -> np.ndarray:
        return self._apply(self.H, np.asarray(world))

    def to_world(self, pixels: Sequence[Sequence[float]] | np.ndarray) -> np.ndarray:
        return self._apply(self.H_inv, np.asarray(pixels))

    def save(self, path: Path | str) -> None:
        """Write the homography as JSON, atomically."""
        path = Path(path)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".part")
        with os.fdopen(fd, "w") as f:
            json.dump({"world_to_pixel": self.H.tolist()}, f)
        os.replace(tmp, path)

    @classmethod
    def load(cls, path: Path | str) -> "FloorCamera":
        try:
            return cls(np.array(json.loads(Path(path).read_text())["world_to_pixel"], dtype=np.float64))
        except (OSError, json.JSONDecodeError, KeyError, TypeError) as exc:
            raise ValueError(f"{path}: not a floor calibration ({type(exc).__name__}: {exc})") from None
