"""``sqkf pioneer-emulator``, and the options a Pioneer body is given on ``sqkf robot``
(argument parsing; the driver is `pioneer.client`, the emulator `pioneer.emulator`)."""

from __future__ import annotations

import argparse
from typing import Any

__all__ = ["add_pioneer_command", "pioneer_opts", "pioneer_from_args", "pose_triple"]

MODELS = ("p3dx", "p3at")


def pose_triple(text: str, what: str) -> tuple[float, float, float]:
    """``x,y,theta`` as three floats; a `ValueError` naming ``what`` otherwise."""
    try:
        x, y, t = (float(v) for v in text.split(","))
    except ValueError:
        raise ValueError(f"{what} {text!r}: expected x,y,theta") from None
    return x, y, t


def pioneer_opts(sp: argparse._ActionsContainer) -> None:
    """What a Pioneer body is built from (``sqkf robot --backend pioneer``)."""
    sp.add_argument("--port", help="pioneer: the serial port (e.g. /dev/ttyUSB0, or an emulator's pty)")
    sp.add_argument("--model", default="p3dx", choices=MODELS, help="with --backend pioneer: which Pioneer")
    sp.add_argument("--mm-per-unit", type=float, default=10.0, help="pioneer: millimetres per world unit")
    sp.add_argument("--origin", default="0,0,0", help="pioneer: world pose x,y,theta of the odometry origin")


def pioneer_from_args(args: argparse.Namespace) -> dict[str, Any]:
    """The Pioneer body's options from `pioneer_opts`."""
    return {"port": args.port, "model": args.model, "mm_per_unit": args.mm_per_unit,
            "origin": pose_triple(args.origin, "--origin")}


def _cmd_pioneer_emulator(args: argparse.Namespace) -> int:
    from pioneer.emulator import ArcosEmulator
    from transport.signals import stop_on_signals

    stop = stop_on_signals()
    emu = ArcosEmulator(args.model, name=args.name, pose=pose_triple(args.pose, "--pose"))
    print(f"PTY {emu.port}", flush=True)
    stop.wait()
    emu.close()
    return 0


def add_pioneer_command(sub: argparse._SubParsersAction) -> None:
    pe = sub.add_parser("pioneer-emulator", help="an ARCOS robot emulator on a pty (prints PTY <path>)")
    pe.add_argument("--model", default="p3dx", choices=MODELS, help="which Pioneer to emulate")
    pe.add_argument("--name", default="sqkf-emulator", help="the robot name its SYNC reply gives")
    pe.add_argument("--pose", default="0,0,0", help="start pose x,y (mm), theta (rad)")
    pe.set_defaults(func=_cmd_pioneer_emulator)
