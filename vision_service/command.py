"""``sqkf vision``: the vision agent's sub-command (argument parsing; serving and the off-line
colour calibration are in `vision_service.process`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from transport.options import zenoh_opts

__all__ = ["add_vision_command"]


def cmd_vision(args: argparse.Namespace) -> int:
    from protocol.keys import DEFAULT_CONNECT, Keys
    from vision_service.process import run_calibrate, run_vision

    if args.action == "calibrate":
        from pydantic import ValidationError

        from vision_service.tuning import Tuning

        given = {name: getattr(args, name) for name in Tuning.model_fields}
        given["area_range"] = _pair(args.area_range, "--area-range")
        try:
            tuning = Tuning(**given)
        except ValidationError as exc:
            raise ValueError("; ".join(f"--{str(e['loc'][0]).replace('_', '-')}: {e['msg']}"
                                       for e in exc.errors())) from None
        classes = run_calibrate(Path(args.image), args.patch, Path(args.out), args.floor_point,
                                Path(args.floor_out) if args.floor_out else None, tuning,
                                Path(args.markers) if args.markers else None, args.method)
        for c in classes:
            area = f", blob {c.area:.0f} px" if c.area else ""
            print(f"{c.name}: hue {c.mean:.1f} ± {c.half_width:.1f} (σ {c.sigma:.2f}), gate S ≥ {c.s_min}, "
                  f"chroma ≥ {c.c_min}{area}")
        print(f"colours -> {args.out}" + (f"; floor -> {args.floor_out}" if args.floor_out else ""))
        return 0
    return run_vision(Keys(args.world), args.connect or [DEFAULT_CONNECT], args.source,
                      Path(args.classes) if args.classes else None, Path(args.floor) if args.floor else None,
                      args.seed, args.robots, args.zenoh_config,
                      _pair(args.world_size, "--world-size"), Path(args.markers) if args.markers else None)


def _pair(text: str, what: str) -> tuple[float, float]:
    try:
        a, b = (float(v) for v in text.split(","))
    except ValueError:
        raise ValueError(f"{what} {text!r}: expected two numbers A,B") from None
    return a, b


def _tuning_flags(group: argparse._ArgumentGroup) -> None:
    """One flag per `Tuning` field, with its default and description."""
    from vision_service.tuning import Tuning

    group.add_argument("--method", default="adaptive", choices=["adaptive", "as-written"],
                       help="adaptive: bands and gates sized from the data; as-written: each colour alone, "
                            "mean ± k·σ")
    for name, f in Tuning.model_fields.items():
        flag = "--" + name.replace("_", "-")
        if name == "area_range":
            group.add_argument(flag, default=",".join(f"{v:g}" for v in f.default), help=f.description + ": LO,HI")
        elif f.default is None:
            group.add_argument(flag, type=int, help=f"{f.description}")
        else:
            group.add_argument(flag, type=type(f.default), default=f.default, help=f.description)


def add_vision_command(sub: argparse._SubParsersAction) -> None:
    vi = sub.add_parser("vision", help="the vision agent (serve), or its off-line colour calibration (calibrate)")
    actions = vi.add_subparsers(dest="action", required=True, parser_class=type(vi), metavar="{serve,calibrate}")
    serve = actions.add_parser("serve", help="track the markers and publish pose estimates on vision/poses")
    zenoh_opts(serve)
    serve.add_argument("--source", default="synthetic",
                       help="synthetic (renders the env's sim/truth), recording:FILE.mcap (renders a recorded "
                            "world), device:N, file:PATH, url:URL or folder:DIR")
    serve.add_argument("--classes", help="colour calibration JSON (sqkf vision calibrate)")
    serve.add_argument("--floor", help="floor homography JSON (written by calibrate with --floor-point)")
    serve.add_argument("--robots", type=int, default=3, help="robots whose markers to track")
    serve.add_argument("--world-size", default="950,700", help="synthetic camera: the floor it sees, W,H world units")
    serve.add_argument("--seed", type=int, default=0, help="seed of the synthetic camera's noise and layout")
    serve.add_argument("--markers", help="a marker file (JSON or TOML: each object's front and back colour, "
                                         "spacing, size): what to track (default: the synthetic world's markers "
                                         "for --robots)")
    serve.set_defaults(func=cmd_vision)

    cal = actions.add_parser("calibrate", help="learn each marker colour from named patches of an image, and fit "
                                               "the floor homography")
    cal.add_argument("image", help="the image to sample")
    cal.add_argument("--patch", action="append", default=[], help="name:x,y,w,h (repeatable)")
    cal.add_argument("--out", required=True, help="where to write the colour classes")
    cal.add_argument("--markers", help="a marker file: every marker colour must have a --patch")
    cal.add_argument("--floor-point", action="append", default=[], help="px,py=wx,wy (four or more)")
    cal.add_argument("--floor-out", help="where to write the floor homography fitted to --floor-point")
    _tuning_flags(cal.add_argument_group("bands and gates (docs/vision.md)"))
    cal.set_defaults(func=cmd_vision)
