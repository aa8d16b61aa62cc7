"""The env's event log (``sqkf env --events FILE``): one JSON line per event the env publishes,
written before the event goes out, so that whatever a robot learned from is in the log even
if the env is killed a moment later. It is also the env's memory across a restart: an env
started on the same file goes on with the round after the last one logged, and holds that
round's step events for robots that lost their wake-up (issue #31)."""

from __future__ import annotations

import json
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator

__all__ = ["EventLog", "Resume", "resume_point", "read_rows"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Resume:
    """Where an env restarted on a log goes on: its first round, and the step events it holds (the
    last round's, and each robot's last step), in the log's order."""

    first_round: int = 0
    held: tuple[tuple[str, dict[str, Any]], ...] = field(default=())  # (the env run that applied it, its fields)


def read_rows(path: Path) -> Iterator[dict[str, Any]]:
    """The log's rows in order; a line cut short by a crash (the last one) is skipped, said once."""
    with open(path, encoding="utf-8") as f:
        for number, line in enumerate(f, 1):
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                log.warning("%s, line %d: not a whole JSON line (cut short by a crash?): skipped", path, number)
                continue
            if isinstance(row, dict) and isinstance(row.get("data"), dict):
                yield row


def resume_point(path: Path) -> Resume:
    """Round numbering and held steps for an env starting on ``path`` (none there: round 0)."""
    if not path.exists():
        return Resume()
    last = -1
    held: list[tuple[int, tuple[str, dict[str, Any]]]] = []  # (its place in the log, the step)
    pushed: dict[int, tuple[int, tuple[str, dict[str, Any]]]] = {}  # robot → its last step
    for n, row in enumerate(r for r in read_rows(path) if r.get("schema") == "StepEvent"):
        data = row["data"]
        step = (n, (str(row.get("run", "")), data))
        if data["round"] != last:
            last, held = data["round"], []
        held.append(step)
        pushed.update((i, step) for i, a in enumerate(data["actions"]) if a >= 0)
    kept = dict([*held, *pushed.values()])
    return Resume(first_round=last + 1, held=tuple(kept[n] for n in sorted(kept)))


def _last_byte(path: Path) -> bytes:
    with open(path, "rb") as f:
        f.seek(-1, 2)
        return f.read(1)


class EventLog:
    """Appends rows, each naming the env run that wrote it; each is flushed to the file before
    the event it records is published."""

    def __init__(self, path: Path, run: str) -> None:
        self.path, self.run = path, run
        cut_short = path.exists() and path.stat().st_size > 0 and _last_byte(path) != b"\n"
        self._file = open(path, "a", encoding="utf-8")
        if cut_short:  # a crash cut the last row short: the next row starts a line of its own
            self._file.write("\n")

    def write(self, schema: str, fields: dict[str, Any]) -> None:
        self._file.write(json.dumps({"t": time.time(), "run": self.run, "schema": schema, "data": fields}) + "\n")
        self._file.flush()

    def close(self) -> None:
        self._file.close()
