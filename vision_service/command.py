"""``sqkf vision``: the vision agent's sub-command (argument parsing; serving and the off-line
colour calibration are in `vision_service.process`)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Callable

__all__ = ["add_vision_command"]


def cmd_vision(args: argparse.Namespace) -> int:
    from protocol.keys import DEFAULT_CONNECT, Keys
    from vision_service.process import run_calibrate, run_vision

    if args.action == "calibrate":
        if not args.image or not args.out:
            raise ValueError("sqkf vision calibrate IMAGE --patch name:x,y,w,h … --out colours.json")
        classes = run_calibrate(Path(args.image), args.patch, Path(args.out), args.floor_point)
        for c in classes:
            print(f"{c.name}: hue {c.mean:.1f} ± {c.half_width:.1f} (σ {c.sigma:.2f}) -> {args.out}")
        return 0
    return run_vision(Keys(args.world), args.connect or [DEFAULT_CONNECT], args.source,
                      Path(args.classes) if args.classes else None, Path(args.floor) if args.floor else None,
                      args.seed, args.robots, args.zenoh_config,
                      tuple(float(v) for v in args.world_size.split(",")))  # type: ignore[arg-type]


def add_vision_command(sub: argparse._SubParsersAction, zenoh_opts: Callable[[argparse.ArgumentParser], None]) -> None:
    vi = sub.add_parser("vision", help="the vision agent (serve), or its off-line colour calibration (calibrate)")
    zenoh_opts(vi)
    vi.add_argument("action", nargs="?", default="serve", choices=["serve", "calibrate"], help="serve poses, or calibrate colours from an image")
    vi.add_argument("image", nargs="?", help="calibrate: the image to sample")
    vi.add_argument("--source", default="synthetic",
                    help="synthetic (renders the env's sim/truth), recording:FILE.mcap (renders a recorded world), "
                         "device:N, file:PATH, url:URL or folder:DIR")
    vi.add_argument("--classes", help="colour calibration JSON (sqkf vision calibrate)")
    vi.add_argument("--floor", help="floor homography JSON (written by calibrate with --floor-point)")
    vi.add_argument("--robots", type=int, default=3, help="robots whose markers to track")
    vi.add_argument("--world-size", default="950,700", help="synthetic camera: the floor it sees, W,H world units")
    vi.add_argument("--seed", type=int, default=0, help="seed of the synthetic camera's noise and layout")
    vi.add_argument("--patch", action="append", default=[], help="calibrate: name:x,y,w,h (repeatable)")
    vi.add_argument("--floor-point", action="append", default=[], help="calibrate: px,py=wx,wy (four or more)")
    vi.add_argument("--out", help="calibrate: where to write the colour classes")
    vi.set_defaults(func=cmd_vision)
