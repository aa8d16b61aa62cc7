"""Draw a recorded round (`world.drawing`) to a file: the last frame as a PNG, or every step as
a GIF or MP4; and find a round in a recording."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Callable, Iterable

import cv2
import numpy as np

from protocol.codec import decode
from protocol.models import StepEvent, WorldEvent
from transport.mcap_log import LoggedMessage
from world.drawing import RoundRecord, draw_frame

__all__ = ["round_from_log", "write_round", "frames_of", "FORMATS"]

FORMATS = (".png", ".gif", ".mp4")


def round_from_log(messages: Iterable[LoggedMessage], round_index: int | None = None) -> RoundRecord:
    """The recorded round ``round_index`` (default: the first round with steps and a snapshot)."""
    worlds: dict[int, list[WorldEvent]] = {}
    steps: dict[int, list[StepEvent]] = {}
    for m in messages:
        if m.schema == "WorldEvent":
            w = decode(m.payload, WorldEvent)
            worlds.setdefault(w.round, []).append(w)
        elif m.schema == "StepEvent":
            s = decode(m.payload, StepEvent)
            steps.setdefault(s.round, []).append(s)
    candidates = sorted(r for r in steps if r in worlds)
    if round_index is None:
        if not candidates:
            raise ValueError("the recording holds no round with both steps and a world snapshot")
        round_index = candidates[0]
    if round_index not in candidates:
        raise ValueError(f"round {round_index} is not in the recording (rounds with steps and a world snapshot: "
                         f"{candidates})")
    by_step: dict[int, StepEvent] = {}
    for s in steps[round_index]:  # a replayed or repeated event counts once
        by_step.setdefault(s.step, s)
    ws = tuple(sorted(worlds[round_index], key=lambda w: (w.world_version, w.step)))
    return RoundRecord(round_index, ws[0], ws, tuple(by_step[k] for k in sorted(by_step)))


def frames_of(rec: RoundRecord, out: Path | str, fps: float = 20.0, max_frames: int = 300) -> int:
    """The progress `write_round` reports for ``out``: each frame drawn, then each written."""
    if Path(out).suffix == ".png":
        return 0
    drawn = len(_frame_indices(len(rec.steps), max_frames))
    return 2 * drawn + int(fps)


def _frame_indices(n_steps: int, max_frames: int) -> list[int]:
    if n_steps + 1 <= max_frames:
        return list(range(n_steps + 1))
    idx = np.linspace(0, n_steps, max_frames).round().astype(int)
    return sorted(set(idx.tolist()))


def _write_gif(frames: list[np.ndarray], path: Path, fps: float, progress: Callable[[int], None],
               colours: int = 64) -> None:
    """One palette for every frame, taken from the last (it holds every colour: the trail, the
    robots, the box), no dithering, and each frame after the first stored as its change: the
    pixels the frame before already shows are transparent, so a 200-step round takes well
    under 1.5 MB (issue #29) rather than 2 MB of whole frames."""
    from PIL import Image

    def indexed(frame: np.ndarray) -> np.ndarray:
        rgb = Image.fromarray(cv2.cvtColor(frame, cv2.COLOR_BGR2RGB))
        return np.asarray(rgb.quantize(palette=palette, dither=Image.Dither.NONE))

    unchanged = colours - 1  # an index no colour of the palette uses
    palette = Image.fromarray(cv2.cvtColor(frames[-1], cv2.COLOR_BGR2RGB)).quantize(
        colors=unchanged, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    rgb_palette = palette.getpalette() or []
    images, before = [], None
    for frame in frames:
        now = indexed(frame)
        delta = now if before is None else np.where(now == before, unchanged, now).astype(np.uint8)
        image = Image.fromarray(delta, mode="P")
        image.putpalette(rgb_palette)
        images.append(image)
        before = now
        progress(1)
    images[0].save(path, format="GIF", save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0,
                   optimize=False, transparency=unchanged, disposal=1)


def write_round(rec: RoundRecord, out: Path | str, fps: float = 20.0, max_frames: int = 300,
                max_side: int = 720, progress: Callable[[int], None] | None = None) -> Path:
    """Write ``out`` (.png: the whole round in one picture; .gif / .mp4: step by step), atomically.
    ``progress(n)`` is told of every n frames drawn and of every n written (`frames_of`)."""
    progress = progress or (lambda _n: None)
    out = Path(out)
    if out.suffix not in FORMATS:
        raise ValueError(f"{out}: the output must end in one of {', '.join(FORMATS)}")
    if fps <= 0:
        raise ValueError(f"fps: must be > 0, got {fps}")
    tmp = out.with_name(f"{out.stem}.part{out.suffix}")
    if out.suffix == ".png":
        if not cv2.imwrite(str(tmp), draw_frame(rec, len(rec.steps), max_side)):
            raise OSError(f"{out}: OpenCV could not write the PNG")
    else:
        frames = []
        for i in _frame_indices(len(rec.steps), max_frames):
            frames.append(draw_frame(rec, i, max_side))
            progress(1)
        frames += [frames[-1]] * int(fps)  # hold the end for a second
        if out.suffix == ".gif":
            _write_gif(frames, tmp, fps, progress)
        else:
            h, w = frames[0].shape[:2]
            writer = cv2.VideoWriter(str(tmp), cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
            if not writer.isOpened():
                raise OSError(f"{out}: OpenCV has no MP4 encoder here")
            for f in frames:
                writer.write(f)
                progress(1)
            writer.release()
    os.replace(tmp, out)
    return out

