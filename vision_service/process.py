"""``sqkf vision``: the vision agent as its own process, and ``sqkf vision calibrate``,
the off-line step that samples each blob colour (§5.4.2) and fits the floor homography."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import cv2
import numpy as np

from protocol.keys import Keys
from vision_service.camera import FloorCamera
from vision_service.calibration import Tuning, calibrate_alone, calibrate_set
from vision_service.classes import ColourClass, load_classes, save_classes
from vision_service.marker_file import load_markers, marker_colours
from vision_service.markers import default_layout
from vision_service.synthetic import Camera, blob_patches, default_camera, random_scene
from vision_service.tracker import Tracker

__all__ = ["run_vision", "run_calibrate", "parse_patch", "parse_floor_point"]


def parse_patch(text: str) -> tuple[str, tuple[int, int, int, int]]:
    """``name:x,y,w,h`` → (name, region)."""
    name, _, rest = text.partition(":")
    try:
        x, y, w, h = (int(v) for v in rest.split(","))
    except ValueError:
        raise ValueError(f"--patch {text!r}: expected name:x,y,w,h") from None
    return name, (x, y, w, h)


def parse_floor_point(text: str) -> tuple[tuple[float, float], tuple[float, float]]:
    """``px,py=wx,wy`` → (pixel, world)."""
    try:
        px, wd = text.split("=")
        p = tuple(float(v) for v in px.split(","))
        w = tuple(float(v) for v in wd.split(","))
        assert len(p) == 2 and len(w) == 2
    except (ValueError, AssertionError):
        raise ValueError(f"--floor-point {text!r}: expected px,py=wx,wy") from None
    return p, w  # type: ignore[return-value]


def run_calibrate(image: Path, patches: Sequence[str], out: Path, floor_points: Sequence[str] = (),
                  floor_out: Path | None = None, tuning: Tuning | None = None, markers: Path | None = None,
                  method: str = "adaptive") -> list[ColourClass]:
    """§5.4.2's off-line step: every colour learnt from the patches named after it (``adaptive``:
    bands and gates sized from the data, `vision_service.calibration`; ``as-written``: each
    colour alone, mean ± k·σ), written to ``out``; with floor points, the homography to ``floor_out``."""
    frame = cv2.imread(str(image), cv2.IMREAD_COLOR)
    if frame is None:
        raise ValueError(f"{image}: not a readable image")
    regions: dict[str, list[tuple[int, int, int, int]]] = {}
    for text in patches:
        name, region = parse_patch(text)
        regions.setdefault(name, []).append(region)
    if not regions:
        raise ValueError("--patch: give at least one name:x,y,w,h")
    if markers is not None:
        wanted = marker_colours(load_markers(markers))
        missing, unknown = [c for c in wanted if c not in regions], [c for c in regions if c not in wanted]
        if missing or unknown:
            raise ValueError(f"--patch: {markers} names the colours {', '.join(wanted)}"
                             + (f"; no patch for {', '.join(missing)}" if missing else "")
                             + (f"; {', '.join(unknown)} is no marker's colour" if unknown else ""))
    if floor_points and floor_out is None:
        raise ValueError("--floor-point: say where the floor homography goes with --floor-out FILE.json")
    t = tuning or Tuning()
    if method == "adaptive":
        classes = calibrate_set(frame, regions, t)
    elif method == "as-written":
        classes = [calibrate_alone(name, frame, rs, k=t.k) for name, rs in regions.items()]
    else:
        raise ValueError(f"--method: adaptive or as-written, not {method!r}")
    floor = FloorCamera.fit(*zip(*(parse_floor_point(p) for p in floor_points))) if floor_points else None
    save_classes(out, classes)
    if floor is not None and floor_out is not None:
        floor.save(floor_out)
    return classes


def run_vision(keys: Keys, connect: list[str], source: str, classes_file: Path | None, floor_file: Path | None,
               seed: int, n_robots: int, zenoh_config: str | None = None,
               world_size: tuple[float, float] = (950.0, 700.0), markers: Path | None = None) -> int:
    from transport.signals import stop_on_signals
    from transport.zenoh_session import ZenohTransport

    stop = stop_on_signals()
    layout = load_markers(markers) if markers is not None else default_layout(n_robots)
    floor = FloorCamera.load(floor_file) if floor_file else default_camera(world=world_size)
    rng = np.random.default_rng(seed)
    if classes_file is not None:
        classes = load_classes(classes_file)
        missing = [c for c in marker_colours(layout) if c not in {k.name for k in classes}]
        if missing:
            raise ValueError(f"{classes_file}: no calibration for the marker colours {', '.join(missing)}")
    elif source == "synthetic" or source.startswith("recording:"):  # calibrate on a synthetic frame
        camera = Camera(floor)
        objs = random_scene(rng, layout, world=world_size, margin=min(world_size) / 6)
        classes = calibrate_set(camera.render(objs, rng=rng), blob_patches(camera, objs))
    else:
        raise ValueError("--classes: a real camera needs a colour calibration (sqkf vision calibrate)")
    tracker = Tracker(classes)
    transport = ZenohTransport.open("client", connect=connect, config_file=zenoh_config)
    try:
        if source == "synthetic" or source.startswith("recording:"):
            from vision_service.service import SyntheticVision

            vision = SyntheticVision(transport, keys, Camera(floor), tracker, layout, rng)
            transport.declare_token(keys.alive("vision"))  # after subscribing: whoever waits for it may send
            if source == "synthetic":
                print(f"VISION synthetic camera on {keys.sim_truth} -> {keys.vision_poses}", flush=True)
                stop.wait()
            else:  # the recorded world, drawn step by step
                from transport.mcap_log import read_log

                print(f"VISION {source} -> {keys.vision_poses}", flush=True)
                vision.replay(read_log(source.partition(":")[2]))
            vision.close()
            print(f"vision: {vision.frames} frames", flush=True)
        else:
            from vision_service.service import CameraVision
            from vision_service.sources import open_source

            src = open_source(source)
            transport.declare_token(keys.alive("vision"))
            print(f"VISION {source} -> {keys.vision_poses}", flush=True)
            try:
                n = CameraVision(transport, keys, src, tracker, layout, floor).run(stop)
            finally:
                src.close()
            print(f"vision: {n} frames", flush=True)
    finally:
        transport.close()
    return 0

