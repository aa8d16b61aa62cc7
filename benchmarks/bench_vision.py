"""Milliseconds per 768×492 frame on one core for the box and three robots (8 blobs),
our tracker beside the thesis's method as written, on the same pre-rendered seeded
synthetic frames (issue #6; the thesis's budget was < 500 ms).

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

from vision_service.markers import default_layout, reconstruct  # noqa: E402
from vision_service.synthetic import Camera, default_camera, random_scene, sample_classes  # noqa: E402
from vision_service.tracker import Tracker  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=200)
    args = ap.parse_args()
    cv2.setNumThreads(1)
    print(f"machine: {machine()}; OpenCV {cv2.__version__}, one thread")
    rng = np.random.default_rng(2008)
    layout, floor = default_layout(3), default_camera()
    cam = Camera(floor)  # 3:1 illumination gradient, vignetting, noise σ = 4
    objs = random_scene(rng, layout)
    classes = sample_classes(cam, objs, cam.render(objs, rng=rng))
    frames = [cam.render(random_scene(rng, layout), rng=rng) for _ in range(args.frames)]
    for method in ("ours", "thesis"):
        tracker = Tracker(classes, method=method)
        for f in frames[:10]:
            reconstruct(tracker.detect(f), layout, floor)
        times = []
        for f in frames:
            t0 = time.perf_counter()
            reconstruct(tracker.detect(f), layout, floor)
            times.append(time.perf_counter() - t0)
        s = sorted(times)
        print(f"{method:<7} median {statistics.median(s) * 1e3:6.2f} ms   p99 {s[int(0.99 * (len(s) - 1))] * 1e3:6.2f} ms "
              f"per 768×492 frame (8 blobs, {args.frames} frames)")


if __name__ == "__main__":
    main()
