"""How a command names its world: the ``--world-config``, ``--robots``, ``--max-steps`` and
``--seed`` options, and the `WorldConfig` they make."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from world.config import WorldConfig

__all__ = ["world_opts", "world_from_args"]


def world_opts(sp: argparse.ArgumentParser, seed: int | None = 0, max_steps: bool = True) -> None:
    """``max_steps=False`` for a command that does not run rounds itself (a robot: the env caps them)."""
    sp.add_argument("--world-config", help="JSON file of WorldConfig fields")
    sp.add_argument("--robots", type=int, help="number of robots (default 3)")
    if max_steps:
        sp.add_argument("--max-steps", type=int, help="step cap per round (default 5000)")
    sp.add_argument("--seed", type=int, default=seed, help="seed of the layouts and the learners' draws")


def world_from_args(args: argparse.Namespace) -> WorldConfig:
    """``--world-config FILE.json``, then ``--robots`` and ``--max-steps``."""
    data: dict[str, Any] = {}
    if getattr(args, "world_config", None):
        data = json.loads(Path(args.world_config).read_text())
    if getattr(args, "robots", None):
        data["n_robots"] = args.robots
    if getattr(args, "max_steps", None):
        data["max_steps"] = args.max_steps
    return WorldConfig(**data)
