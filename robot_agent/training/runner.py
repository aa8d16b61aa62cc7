"""Run several protocols side by side in worker processes (spawned, never forked) with
one rich progress display. Each case writes to its own folder."""

from __future__ import annotations

import multiprocessing as mp
import os
import queue
import threading
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from env_service.config import WorldConfig
from robot_agent.learners import LearnerConfig
from robot_agent.training.experiment import Protocol, run_protocol

__all__ = ["Case", "run_cases", "case_dir"]

Case = tuple[str, WorldConfig, LearnerConfig]
_QUEUE: Any = None


def _init(q: Any) -> None:
    global _QUEUE
    _QUEUE = q
    parent = os.getppid()

    def exit_with_parent() -> None:
        # A worker whose parent was killed would otherwise train on, orphaned, for hours.
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=exit_with_parent, daemon=True).start()


def _report(label: str) -> Any:
    def progress(phase: str, n: int) -> None:
        _QUEUE.put((label, phase, n))
    return progress


def _work(label: str, world: dict[str, Any], learner: dict[str, Any], protocol: Protocol, out: str | None,
          bounds: list[int | None] | None) -> dict[str, Any]:
    summary = run_protocol(WorldConfig(**world), LearnerConfig(**learner), protocol, Path(out) if out else None,
                           _report(label), bounds)
    summary.pop("_results")
    return summary


def run_cases(cases: list[Case], protocol: Protocol, out_dir: Path | None, jobs: int = 2,
              show_progress: bool = True, bounds: dict[str, list[int | None]] | None = None
              ) -> dict[str, dict[str, Any]]:
    """Run every case's protocol; returns label → summary. ``bounds``: per case label, the
    optimal-planner bound of each evaluation layout (steps ÷ optimal in the summaries)."""
    ctx = mp.get_context("spawn")
    q = ctx.Queue()
    totals = {"untrained": protocol.untrained, "train": protocol.train, "trained": protocol.trained}
    results: dict[str, dict[str, Any]] = {}
    with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                  disable=not show_progress) as bar, \
            ProcessPoolExecutor(max_workers=max(1, jobs), mp_context=ctx, initializer=_init, initargs=(q,)) as pool:
        tasks = {(label, ph): bar.add_task(f"{label:<22} {ph}", total=n) for label, _, _ in cases
                 for ph, n in totals.items()}
        futures = {pool.submit(_work, label, w.model_dump(), lc.model_dump(), protocol,
                               str(case_dir(out_dir, label)) if out_dir else None,
                               (bounds or {}).get(label)): label for label, w, lc in cases}
        pending = set(futures)
        while pending:
            try:
                while True:
                    label, ph, n = q.get(timeout=0.2)
                    bar.advance(tasks[(label, ph)], n)
            except queue.Empty:
                pass
            for fut in [f for f in pending if f.done()]:
                pending.discard(fut)
                results[futures[fut]] = fut.result()
    return {label: results[label] for label, _, _ in cases}


def case_dir(out_dir: Path, label: str) -> Path:
    """Where a case's files go: its label made safe for a folder name."""
    return out_dir / "".join(c if c.isalnum() or c in "-_." else "_" for c in label)
