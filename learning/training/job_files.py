"""Where one job's checkpoint and result files live, whichever process trains it.

A job's folder holds its results (``rounds.csv``, ``summary.json``, ``tables.npz`` and its
sidecar) and, last, ``job.json``: what was run, so a later run with the same arguments knows the
job is finished and skips it. While it trains, ``checkpoint.ckpt`` holds its progress. Only the
driver of a run writes results; a worker on this machine writes its checkpoints straight to the
folder, a worker on a cluster hands them to the driver (`learning.training.cluster`).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Protocol

from transport.files import atomic_write_bytes

__all__ = ["Checkpoints", "FolderCheckpoints", "CHECKPOINT", "MARKER", "write_results", "drop_checkpoint",
           "finished_summary"]

CHECKPOINT = "checkpoint.ckpt"
MARKER = "job.json"  # written last: a folder that has it holds a whole job's results


class Checkpoints(Protocol):
    """A job's checkpoint store: the latest checkpoint's bytes, if any, and a place for the next;
    ``where`` names it in an error."""

    where: str

    def load(self) -> bytes | None: ...

    def save(self, data: bytes) -> None: ...


class FolderCheckpoints:
    """The checkpoint as a file in the job's folder, written atomically."""

    def __init__(self, folder: Path) -> None:
        self.path = Path(folder) / CHECKPOINT
        self.where = str(self.path)

    def load(self) -> bytes | None:
        return self.path.read_bytes() if self.path.exists() else None

    def save(self, data: bytes) -> None:
        atomic_write_bytes(self.path, data)


def write_results(folder: Path, files: dict[str, bytes]) -> None:
    """A finished job's files, each atomically and the marker last; then its checkpoint goes."""
    folder = Path(folder)
    for name, data in sorted(files.items(), key=lambda item: item[0] == MARKER):
        atomic_write_bytes(folder / name, data)
    drop_checkpoint(folder)


def drop_checkpoint(folder: Path) -> None:
    """A finished job's checkpoint goes: after its results, or, found beside them by a run started
    again, left by a stop that came between the marker and its removal."""
    (Path(folder) / CHECKPOINT).unlink(missing_ok=True)


def finished_summary(folder: Path, marker: bytes) -> dict[str, Any] | None:
    """The summary of a job this folder holds whole, if it is the job ``marker`` describes."""
    folder = Path(folder)
    try:
        if (folder / MARKER).read_bytes() != marker:
            return None
        return json.loads((folder / "summary.json").read_bytes())
    except (OSError, ValueError):  # not there, or not ours: the job runs again
        return None
