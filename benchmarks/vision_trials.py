"""The tracker under a lab's lighting (issue #20): for each condition of
`vision_service.trials`, the share of frames in which the worst-served object's pose came
out correct (within 5 px and 10°), the false poses, and the median errors, for the
calibration that follows the data beside the one before it (each colour alone, ±3 hue
units at least, S ≥ 60) and the thesis's method as written. One calibration on one clean
frame; the same seeded frames for all three.

    python benchmarks/vision_trials.py [--frames 30]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cv2

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import machine  # noqa: E402

from vision_service.tracker import Tracker  # noqa: E402
from vision_service.trials import CONDITIONS, lab_camera, lab_classes, run_condition  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=30)
    args = ap.parse_args()
    cv2.setNumThreads(1)
    print(f"machine: {machine()}; OpenCV {cv2.__version__}; {args.frames} frames per condition")
    camera = lab_camera()
    adaptive, before = lab_classes(camera), lab_classes(camera, adaptive=False)
    trackers = {"adaptive": lambda: Tracker(adaptive), "before": lambda: Tracker(before),
                "thesis": lambda: Tracker(before, method="thesis")}
    print("| condition | " + " | ".join(f"{n}: worst object, false, median px / °" for n in trackers) + " |")
    print("|---|" + "---:|" * len(trackers))
    passed = dict.fromkeys(trackers, 0)
    for cond in CONDITIONS:
        cells = []
        for name, make in trackers.items():
            r = run_condition(cond, make, camera, frames=args.frames)
            ok = r.worst_rate >= 0.95 and r.false_poses == 0
            passed[name] += ok
            cells.append(f"{r.worst_rate:4.0%}, {r.false_poses}, {r.median_px:.2f} / {r.median_deg:.1f}"
                         + (" ✓" if ok else ""))
        print(f"| {cond.name} | " + " | ".join(cells) + " |", flush=True)
    print("conditions passed (every object ≥ 95 % correct, no false pose): "
          + ", ".join(f"{n} {k} of {len(CONDITIONS)}" for n, k in passed.items()))


if __name__ == "__main__":
    main()
