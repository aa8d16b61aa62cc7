"""Run several protocols side by side in worker processes (spawned, never forked) with
one rich progress display: every case × seed is one job, writing to its own folder."""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import queue
import signal
import threading
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Iterator

from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from world.config import WorldConfig
from learning.learners import LearnerConfig
from learning.training.experiment import Protocol, run_protocol

__all__ = ["Case", "Job", "run_cases", "run_jobs", "case_dir", "seed_jobs"]

Case = tuple[str, WorldConfig, LearnerConfig]


@dataclass(frozen=True)
class Job:
    """One protocol run: a case under one seed, with its output folder and the optimal bounds
    of its evaluation layouts (for steps ÷ optimal)."""

    label: str
    world: WorldConfig
    learner: LearnerConfig
    protocol: Protocol
    out: Path | None = None
    bounds: list[int | None] | None = None
_QUEUE: Any = None


def _init(q: Any) -> None:
    global _QUEUE
    _QUEUE = q
    parent = os.getppid()
    # a terminal's Ctrl-C reaches the whole process group: the parent alone takes it, and stops
    # the workers itself (their checkpoints are written atomically, so a run resumes from them);
    # a worker is born with SIGINT blocked (`_spawned_without_ctrl_c`), and ignores it too
    signal.signal(signal.SIGINT, signal.SIG_IGN)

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


@contextlib.contextmanager
def _spawned_without_ctrl_c() -> Iterator[None]:
    """Processes spawned meanwhile (the workers, the resource tracker) start with SIGINT blocked (a
    signal mask is kept across exec), so a Ctrl-C while one still starts cannot break its
    interpreter's start-up; this process gets the Ctrl-C once the window ends, not never."""
    before = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, before)


def run_jobs(jobs: list[Job], workers: int = 2, show_progress: bool = True) -> dict[str, dict[str, Any]]:
    """Run every job's protocol, ``workers`` at a time; returns label → summary (labels are unique)."""
    labels = [j.label for j in jobs]
    if len(set(labels)) != len(labels):
        raise ValueError(f"jobs: labels must be unique, got {labels}")
    ctx = mp.get_context("spawn")
    # a queue starts multiprocessing's resource tracker; the pool's own queues are made here too, so a
    # Ctrl-C cannot land between a semaphore's registration with the tracker and its finaliser (the
    # tracker then warns of a leak on stderr)
    with _spawned_without_ctrl_c():
        q = ctx.Queue()
        pool = ProcessPoolExecutor(max_workers=max(1, workers), mp_context=ctx, initializer=_init, initargs=(q,))
    results: dict[str, dict[str, Any]] = {}
    with pool, Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                        disable=not show_progress) as bar:
        tasks = {j.label: bar.add_task(f"{j.label:<30}", total=j.protocol.untrained + j.protocol.train
                                       + j.protocol.trained) for j in jobs}
        try:
            with _spawned_without_ctrl_c():
                futures = {pool.submit(_work, j.label, j.world.model_dump(), j.learner.model_dump(), j.protocol,
                                       str(j.out) if j.out else None, j.bounds): j.label for j in jobs}
            pending = set(futures)
            while pending:
                try:
                    while True:
                        label, _, n = q.get(timeout=0.2)
                        bar.advance(tasks[label], n)
                except queue.Empty:
                    pass
                for fut in [f for f in pending if f.done()]:
                    pending.discard(fut)
                    results[futures[fut]] = fut.result()
        except BaseException:  # stopped (a signal) or failed: no worker trains on, and none is waited for
            pool.shutdown(wait=False, cancel_futures=True)
            for worker in mp.active_children():
                worker.terminate()
            raise
    return {label: results[label] for label in labels}


def run_cases(cases: list[Case], protocol: Protocol, out_dir: Path | None, jobs: int = 2,
              show_progress: bool = True, bounds: dict[str, list[int | None]] | None = None
              ) -> dict[str, dict[str, Any]]:
    """Every case under ``protocol``'s one seed; returns label → summary. ``bounds``: per case
    label, the optimal-planner bound of each evaluation layout (steps ÷ optimal)."""
    return run_jobs([Job(label, w, lc, protocol, case_dir(out_dir, label) if out_dir else None,
                         (bounds or {}).get(label)) for label, w, lc in cases], jobs, show_progress)


def seed_jobs(cases: list[Case], protocol: Protocol, seeds: list[int], out_dir: Path | None,
              bounds: dict[tuple[str, int], list[int | None]] | None = None) -> list[Job]:
    """One job per case and seed, each in ``<case>/seed<k>/``, labelled ``<case>@<k>``."""
    return [Job(f"{label}@{k}", w, lc, replace(protocol, seed=k),
                case_dir(out_dir, label) / f"seed{k}" if out_dir else None, (bounds or {}).get((label, k)))
            for label, w, lc in cases for k in seeds]


def case_dir(out_dir: Path, label: str) -> Path:
    """Where a case's files go: its label made safe for a folder name."""
    return out_dir / "".join(c if c.isalnum() or c in "-_." else "_" for c in label)
