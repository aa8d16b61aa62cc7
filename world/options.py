"""How a command names its world: the ``--world-config``, ``--robots``, ``--max-steps`` and
``--seed`` options, and the `WorldConfig` they make."""

from __future__ import annotations

import argparse
from typing import Any

from pydantic import ValidationError

from protocol.config_files import read_config_file, validation_message
from world.config import WorldConfig

__all__ = ["world_opts", "world_from_args"]


def world_opts(sp: argparse._ActionsContainer, seed: int | None = 0, max_steps: bool = True,
               seed_flag: bool = True) -> None:
    """``max_steps=False`` for a command that does not run rounds itself (a robot: the env caps them);
    ``seed_flag=False`` for one that takes ``--seeds`` instead (one seeds flag per command)."""
    sp.add_argument("--world-config", help="JSON file of WorldConfig fields")
    sp.add_argument("--robots", type=int, help="number of robots (default 3)")
    if max_steps:
        sp.add_argument("--max-steps", type=int, help="step cap per round (default 5000)")
    if seed_flag:
        sp.add_argument("--seed", type=int, default=seed, help="seed of the layouts and the learners' draws")


def world_from_args(args: argparse.Namespace) -> WorldConfig:
    """``--world-config FILE.json``, then ``--robots`` and ``--max-steps``."""
    data: dict[str, Any] = {}
    if path := getattr(args, "world_config", None):
        data = read_config_file(path, "--world-config")
    if getattr(args, "robots", None):
        data["n_robots"] = args.robots
    if getattr(args, "max_steps", None):
        data["max_steps"] = args.max_steps
    try:
        return WorldConfig(**data)
    except ValidationError as exc:
        where = f"--world-config {path}" if path else "the world"
        raise ValueError(f"{where}: {validation_message(exc, WorldConfig)}") from None
