"""Milliseconds per 768×492 frame on one core for the box and three robots (8 blobs), on the
same pre-rendered seeded synthetic frames: the tracker with the calibration that follows the
data (issue #20) beside each colour calibrated alone (the calibration before it) and the
thesis's method as written (the thesis's budget was < 500 ms; ours is 5 ms). Two sets of
frames: the default world's markers under the default camera (a 3:1 gradient), and a lab's
own markers (saturation 210), clean and under a 10 % colour cast (the white-balance hold at work).

    python benchmarks/bench_vision.py [--frames 200]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import machine  # noqa: E402

from vision_service.calibration import calibrate_set  # noqa: E402
from vision_service.lighting import white_balance  # noqa: E402
from vision_service.markers import default_layout, reconstruct  # noqa: E402
from vision_service.synthetic import Camera, blob_patches, default_camera, random_scene, sample_classes  # noqa: E402
from vision_service.tracker import Tracker  # noqa: E402
from vision_service.trials import LAB_MARKERS, lab_camera, lab_classes  # noqa: E402


def _time(tracker: Tracker, frames: list[np.ndarray], layout, floor) -> tuple[float, float]:
    for f in frames[:10]:
        reconstruct(tracker.detect(f), layout, floor)
    times = []
    for f in frames:
        t0 = time.perf_counter()
        reconstruct(tracker.detect(f), layout, floor)
        times.append(time.perf_counter() - t0)
    s = sorted(times)
    return statistics.median(s) * 1e3, s[int(0.99 * (len(s) - 1))] * 1e3


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=200)
    args = ap.parse_args()
    cv2.setNumThreads(1)
    print(f"machine: {machine()}; OpenCV {cv2.__version__}, one thread; {args.frames} frames a set")
    rng = np.random.default_rng(2008)
    layout, floor = default_layout(3), default_camera()
    cam = Camera(floor)  # 3:1 illumination gradient, vignetting, noise σ = 4
    objs = random_scene(rng, layout)
    first = cam.render(objs, rng=rng)
    alone, adaptive = sample_classes(cam, objs, first, adaptive=False), calibrate_set(first, blob_patches(cam, objs))
    frames = [cam.render(random_scene(rng, layout), rng=rng) for _ in range(args.frames)]
    lab = lab_camera()
    lab_frames = [lab.render(random_scene(rng, LAB_MARKERS), rng=rng) for _ in range(args.frames)]
    cast = [white_balance(f, 0.1) for f in lab_frames]
    lab_adaptive, lab_alone = lab_classes(lab), lab_classes(lab, adaptive=False)
    rows = [("default markers", "adaptive (ours)", Tracker(adaptive), frames, layout, floor),
            ("default markers", "each colour alone", Tracker(alone), frames, layout, floor),
            ("default markers", "thesis as written", Tracker(alone, method="thesis"), frames, layout, floor),
            ("lab markers", "adaptive (ours)", Tracker(lab_adaptive), lab_frames, LAB_MARKERS, lab.floor),
            ("lab markers", "each colour alone", Tracker(lab_alone), lab_frames, LAB_MARKERS, lab.floor),
            ("lab markers, 10 % cast", "adaptive (ours)", Tracker(lab_adaptive), cast, LAB_MARKERS, lab.floor)]
    print("| frames | calibration | median ms | p99 ms |")
    print("|---|---|---:|---:|")
    for what, how, tracker, fs, lay, fl in rows:
        med, p99 = _time(tracker, fs, lay, fl)
        print(f"| {what} | {how} | {med:.2f} | {p99:.2f} |", flush=True)


if __name__ == "__main__":
    main()
