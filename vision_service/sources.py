"""Camera sources: ``cv2.VideoCapture`` (a device number, a file or a stream URL) and a
folder of images, behind one small interface. (The synthetic camera renders the
simulated world instead: `vision_service.service.SyntheticVision`.)"""

from __future__ import annotations

from pathlib import Path
from typing import Iterator, Protocol

import cv2
import numpy as np

__all__ = ["FrameSource", "VideoSource", "FolderSource", "open_source"]

_IMAGES = {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff"}


class FrameSource(Protocol):
    def frames(self) -> Iterator[np.ndarray]: ...

    def close(self) -> None: ...


class VideoSource:
    def __init__(self, spec: int | str) -> None:
        self.capture = cv2.VideoCapture(spec)
        if not self.capture.isOpened():
            raise ValueError(f"camera source {spec!r}: cannot be opened")

    def frames(self) -> Iterator[np.ndarray]:
        while True:
            ok, frame = self.capture.read()
            if not ok:
                return
            yield frame

    def close(self) -> None:
        self.capture.release()


class FolderSource:
    def __init__(self, folder: Path | str) -> None:
        self.paths = sorted(p for p in Path(folder).iterdir() if p.suffix.lower() in _IMAGES)
        if not self.paths:
            raise ValueError(f"camera source {folder}: no images ({', '.join(sorted(_IMAGES))})")

    def frames(self) -> Iterator[np.ndarray]:
        for p in self.paths:
            frame = cv2.imread(str(p), cv2.IMREAD_COLOR)
            if frame is None:
                raise ValueError(f"{p}: not a readable image")
            yield frame

    def close(self) -> None:
        pass


def open_source(spec: str) -> FrameSource:
    """``device:N``, ``file:PATH``, ``url:URL`` or ``folder:DIR``."""
    kind, _, arg = spec.partition(":")
    if not arg:
        raise ValueError(f"source {spec!r}: expected device:N, file:PATH, url:URL or folder:DIR")
    if kind == "device":
        return VideoSource(int(arg))
    if kind in ("file", "url"):
        return VideoSource(arg)
    if kind == "folder":
        return FolderSource(arg)
    raise ValueError(f"source {spec!r}: unknown kind {kind!r}")
