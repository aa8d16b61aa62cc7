"""Save and load a team's learner state as one ``.npz`` (+ a JSON sidecar), atomically.

The metadata (learner, parameters, seed, rounds trained) is embedded in the archive as
well, so the sidecar is for people and the archive alone is enough to check a load.
A robot process loads only its own part (`load_robot_arrays`).
"""

from __future__ import annotations

import json
import zipfile
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from learning.learners.config import LearnerConfig
from transport.files import atomic_write_bytes
from transport.npz import npz_bytes

__all__ = ["save_team", "team_file_bytes", "load_team_arrays", "load_robot_arrays", "read_metadata", "TableFileError", "FORMAT_VERSION"]

FORMAT_VERSION = 1
_META_KEY = "__meta__"


class TableFileError(ValueError):
    """A table file is unreadable or does not match the configuration."""


def team_file_bytes(config: LearnerConfig, robots: list[dict[str, np.ndarray]] | dict[int, dict[str, np.ndarray]],
                    meta: dict[str, Any]) -> tuple[bytes, bytes]:
    """The archive and its JSON sidecar of a table file (`save_team`), as bytes that depend on
    the tables alone (`transport.npz`)."""
    robots = dict(enumerate(robots)) if isinstance(robots, list) else robots
    full_meta = {"format_version": FORMAT_VERSION, "learner": config.kind, "config": config.model_dump(),
                 "robots": sorted(robots), **meta}
    arrays = {f"r{i}.{name}": arr for i, robot in robots.items() for name, arr in robot.items()}
    arrays[_META_KEY] = np.frombuffer(json.dumps(full_meta).encode(), dtype=np.uint8)
    return npz_bytes(arrays, compress=True), json.dumps(full_meta, indent=2).encode()


def save_team(path: Path, config: LearnerConfig, robots: list[dict[str, np.ndarray]] | dict[int, dict[str, np.ndarray]],
              meta: dict[str, Any]) -> None:
    """Write robots' arrays (``r<i>.<name>``) and the metadata to ``path``; ``robots`` is
    every robot in order, or {robot id: arrays} for a file holding only some (a robot
    process saving its own tables)."""
    path = Path(path)
    if path.suffix != ".npz":
        raise ValueError(f"path: table files end in .npz, got {path.name!r}")
    archive, sidecar = team_file_bytes(config, robots, meta)
    atomic_write_bytes(path, archive)
    atomic_write_bytes(path.with_suffix(".json"), sidecar)


def _open(path: Path) -> Any:
    path = Path(path)
    if not path.is_file():
        raise TableFileError(f"{path}: no such table file")
    try:
        return np.load(path, allow_pickle=False)
    except (OSError, ValueError, zipfile.BadZipFile, EOFError):
        raise _damaged(path) from None


def _damaged(path: Path) -> TableFileError:
    # numpy reads a file that is not a zip as a pickle, and advises loading it unsafely: never
    return TableFileError(f"{path}: damaged, or not a table file (not the .npz archive `sqkf train --out` writes)")


def read_metadata(path: Path) -> dict[str, Any]:
    with _open(path) as data:
        if _META_KEY not in data.files:
            raise TableFileError(f"{path}: no metadata; not written by save_team")
        try:
            return json.loads(bytes(data[_META_KEY]).decode())
        except (OSError, ValueError, zipfile.BadZipFile, zlib.error, EOFError):
            raise _damaged(path) from None


def _check(meta: dict[str, Any], config: LearnerConfig, path: Path) -> None:
    if meta.get("format_version") != FORMAT_VERSION:
        raise TableFileError(f"{path}: format_version {meta.get('format_version')} is not {FORMAT_VERSION}")
    saved = meta.get("config", {})
    for name in ("kind", "n_robots", "n_states", "n_actions"):
        if saved.get(name) != getattr(config, name):
            raise TableFileError(f"{path}: {name} is {saved.get(name)!r} in the file but {getattr(config, name)!r} "
                                 "in the configuration")


def load_team_arrays(path: Path, config: LearnerConfig) -> tuple[list[dict[str, np.ndarray]], dict[str, Any]]:
    """Every robot's arrays and the metadata; raises `TableFileError` on any mismatch."""
    meta = read_metadata(path)
    _check(meta, config, Path(path))
    robots: list[dict[str, np.ndarray]] = [{} for _ in range(config.n_robots)]
    with _open(path) as data:
        try:
            for key in data.files:
                if key == _META_KEY:
                    continue
                head, _, name = key.partition(".")
                robots[int(head[1:])][name] = data[key]
        except (OSError, ValueError, zipfile.BadZipFile, zlib.error, EOFError):
            raise _damaged(path) from None
    return robots, meta


def load_robot_arrays(path: Path, config: LearnerConfig, robot: int) -> dict[str, np.ndarray]:
    """Only robot ``robot``'s arrays (what a robot process needs)."""
    if not 0 <= robot < config.n_robots:
        raise TableFileError(f"robot: {robot} outside 0..{config.n_robots - 1}")
    robots, _ = load_team_arrays(path, config)
    if not robots[robot]:
        raise TableFileError(f"{path}: holds no tables for robot {robot}")
    return robots[robot]
