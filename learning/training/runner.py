"""Run many protocols, each job (case × seed) in its own folder, on this machine's process pool
or on a Ray cluster (`learning.training.cluster`), under one progress bar.

The driver (this process) is the only writer of results: a worker returns its job's files and
the driver writes them, the marker last (`learning.training.job_files`). A job whose folder
already holds its results is skipped, so a run stopped and started again with the same
arguments runs only what is left, and resumes each unfinished job from its checkpoint. A failed
job does not stop the others; the run ends with an error naming every failed job.
"""

from __future__ import annotations

import contextlib
import json
import multiprocessing as mp
import os
import queue
import signal
import threading
import time
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass, replace
from multiprocessing import resource_tracker
from pathlib import Path
from typing import Any, Callable, Iterator, NamedTuple, Protocol as Interface

from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from world.config import WorldConfig
from learning.learners import LearnerConfig
from learning.training.experiment import Protocol, job_marker, run_protocol
from learning.training.job_files import Checkpoints, FolderCheckpoints, drop_checkpoint, finished_summary, write_results

__all__ = ["Case", "Job", "JobEvent", "JobsFailed", "Backend", "LocalPool", "run_cases", "run_jobs", "case_dir", "seed_jobs",
           "job_error"]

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

    @property
    def rounds(self) -> int:
        return self.protocol.untrained + self.protocol.train + self.protocol.trained

    @property
    def marker(self) -> bytes:
        return job_marker(self.world, self.learner, self.protocol, self.bounds)

    def args(self) -> tuple[Any, ...]:
        """What a worker needs, in plain values (a worker may run another interpreter, elsewhere)."""
        return (self.label, self.world.model_dump(), self.learner.model_dump(), self.protocol, self.bounds)


class JobEvent(NamedTuple):
    """What a backend saw of a job: ``started`` (again, after a lost worker), ``resumed`` (from a
    checkpoint at train round ``n``), ``progress`` (``n`` rounds more), ``done`` (``payload``: its
    summary and files) or ``failed`` (``payload``: the error)."""

    kind: str
    label: str
    n: int = 0
    payload: Any = None


class Backend(Interface):
    def start(self, jobs: list[Job]) -> None: ...

    def poll(self, timeout: float) -> list[JobEvent]: ...

    def stop(self) -> None: ...

    def close(self) -> None: ...


class JobsFailed(RuntimeError):
    """Some jobs failed; the others' results are written."""


def job_error(job: Job, error: str) -> str:
    return f"{job.label} (learner {job.learner.kind}, seed {job.protocol.seed}) failed: {error}"


def train_job(label: str, world: dict[str, Any], learner: dict[str, Any], protocol: Protocol,
              bounds: list[int | None] | None, checkpoints: Checkpoints | None,
              note: Callable[[str, int], None]) -> dict[str, Any]:
    """One job in a worker: its protocol, with ``note(kind, n)`` told what happens; returns the
    summary with its files (``_files``), which the driver writes."""
    note("started", 0)
    began = time.time()
    summary = run_protocol(WorldConfig(**world), LearnerConfig(**learner), protocol, None,
                           lambda phase, n: note("resumed" if phase == "resumed" else "progress", n), bounds,
                           checkpoints)
    summary.pop("_results")
    # wall-clock times, for benchmarks/bench_cluster.py; the driver drops them
    summary["_timing"] = {"began": began, "ended": time.time(), "pid": os.getpid()}
    return summary


# --- this machine's pool ------------------------------------------------------------------------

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


def _work(label: str, world: dict[str, Any], learner: dict[str, Any], protocol: Protocol,
          bounds: list[int | None] | None, out: str | None) -> dict[str, Any]:
    def note(kind: str, n: int) -> None:
        _QUEUE.put((kind, label, n))

    return train_job(label, world, learner, protocol, bounds, FolderCheckpoints(Path(out)) if out else None, note)


@contextlib.contextmanager
def _spawned_without_ctrl_c() -> Iterator[None]:
    """Processes spawned meanwhile (the workers, the resource tracker) start with SIGINT blocked (a
    signal mask is kept across exec), so a Ctrl-C while one still starts cannot break its
    interpreter's start-up; this process gets the Ctrl-C once the window ends, not never.
    multiprocessing's resource tracker is started first if it is not running: its start unblocks
    SIGINT in the thread that starts it (protecting itself the same way), which inside the window
    would let every worker spawned after it be born open to a Ctrl-C."""
    resource_tracker.ensure_running()
    before = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, before)


class LocalPool:
    """``workers`` spawned processes (never forked) on this machine; checkpoints go straight to
    each job's folder."""

    def __init__(self, workers: int) -> None:
        self.workers = max(1, workers)
        self.futures: dict[Future[dict[str, Any]], str] = {}

    def start(self, jobs: list[Job]) -> None:
        ctx = mp.get_context("spawn")
        # a queue starts multiprocessing's resource tracker; the pool's own queues are made here too, so a
        # Ctrl-C cannot land between a semaphore's registration with the tracker and its finaliser (the
        # tracker then warns of a leak on stderr)
        with _spawned_without_ctrl_c():
            self.queue = ctx.Queue()
            self.pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=ctx, initializer=_init,
                                            initargs=(self.queue,))
            self.futures = {self.pool.submit(_work, *j.args(), str(j.out) if j.out else None): j.label for j in jobs}

    def poll(self, timeout: float) -> list[JobEvent]:
        events = []
        with contextlib.suppress(queue.Empty):
            events.append(JobEvent(*self.queue.get(timeout=timeout)))
            while True:
                events.append(JobEvent(*self.queue.get_nowait()))
        for fut in [f for f in self.futures if f.done()]:
            label = self.futures.pop(fut)
            try:
                events.append(JobEvent("done", label, payload=fut.result()))
            except Exception as exc:  # noqa: BLE001 - the job's error, reported with its learner and seed
                events.append(JobEvent("failed", label, payload=f"{type(exc).__name__}: {exc}"))
        return events

    def close(self) -> None:
        self.pool.shutdown(wait=True)

    def stop(self) -> None:
        """No worker trains on, and none is waited for."""
        self.pool.shutdown(wait=False, cancel_futures=True)
        for worker in mp.active_children():
            worker.terminate()
        # then wait for the pool's own thread to see them gone and release its queues: a semaphore it still
        # held at exit would make multiprocessing's resource tracker warn of a leak on stderr
        self.pool.shutdown(wait=True)


# --- the driver -----------------------------------------------------------------------------------

class _ProgressBar:
    """The one progress bar: rounds over all jobs, with done / running / failed and an ETA."""

    def __init__(self, jobs: list[Job], skipped: int, show: bool, console: Console) -> None:
        self.jobs = {j.label: j for j in jobs}
        self.counted = dict.fromkeys(self.jobs, 0)
        self.running: set[str] = set()
        self.over: set[str] = set()  # done or failed
        self.done = self.failed = 0
        self.skipped = skipped
        self.display = Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.percentage:>3.0f}%"),
                            TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(), console=console,
                            disable=not show)
        self.task = self.display.add_task("", total=sum(j.rounds for j in jobs) or 1)
        self._describe()

    def _describe(self) -> None:
        queued = len(self.jobs) - self.done - self.failed - len(self.running)
        skipped = f" · {self.skipped} skipped" if self.skipped else ""
        self.display.update(self.task, description=f"jobs: {self.done} done · {len(self.running)} running · "
                                               f"{self.failed} failed · {queued} queued{skipped}")

    def started(self, label: str) -> bool:
        """Whether it is a retry (its worker was lost); its rounds count again from its checkpoint."""
        again = self.counted[label] > 0 or label in self.running
        self.display.advance(self.task, -self.counted[label])
        self.counted[label] = 0
        self.running.add(label)
        self._describe()
        return again

    def progress(self, label: str, n: int) -> None:
        self.counted[label] += n
        self.display.advance(self.task, n)

    def ended(self, label: str, ok: bool) -> None:
        self.running.discard(label)
        self.over.add(label)
        self.display.advance(self.task, self.jobs[label].rounds - self.counted[label])
        self.counted[label] = self.jobs[label].rounds
        self.done, self.failed = self.done + ok, self.failed + (not ok)
        self._describe()


def run_jobs(jobs: list[Job], workers: int = 2, show_progress: bool = True, backend: Backend | None = None,
             console: Console | None = None) -> dict[str, dict[str, Any]]:
    """Every job's protocol, on ``workers`` local processes or on ``backend`` (a Ray cluster:
    `learning.training.cluster.RayCluster`); returns label → summary (labels are unique).
    Finished jobs are read back, not run again."""
    labels = [j.label for j in jobs]
    if len(set(labels)) != len(labels):
        raise ValueError(f"jobs: labels must be unique, got {labels}")
    console = console or Console(stderr=True, soft_wrap=True, highlight=False)
    results: dict[str, dict[str, Any]] = {}
    for j in jobs:
        if j.out is not None and (summary := finished_summary(j.out, j.marker)) is not None:
            results[j.label] = summary
            drop_checkpoint(j.out)  # a stop between its marker and its checkpoint's removal left both
    todo = [j for j in jobs if j.label not in results]
    if results:
        console.print(f"{len(results)} of {len(jobs)} jobs already finished in their folders: not run again")
    if todo:
        errors = _drive(backend or LocalPool(workers), todo, len(results), show_progress, console, results)
        if errors:  # each error was said as its job failed; the line that ends the run counts them
            written = len(jobs) - len(errors)
            raise JobsFailed(f"{len(errors)} of {len(jobs)} jobs failed (each is named above); "
                             + (f"the other {written} jobs' results are written, and " if written else "")
                             + "the same command again runs only what is left")
    return {label: results[label] for label in labels}


def _drive(backend: Backend, todo: list[Job], skipped: int, show: bool, console: Console,
           results: dict[str, dict[str, Any]]) -> list[str]:
    """Run ``todo`` on ``backend`` to the end; each finished job's files written and its summary
    in ``results``; returns the failed jobs' errors."""
    by_label = {j.label: j for j in todo}
    errors: list[str] = []
    bar = _ProgressBar(todo, skipped, show, console)
    try:  # before the bar: a cluster that cannot be joined is said in one line, with no bar above it
        backend.start(todo)
    except BaseException:
        backend.stop()
        raise
    with bar.display:
        try:
            while len(bar.over) < len(todo):
                for ev in backend.poll(0.2):
                    job = by_label[ev.label]
                    if ev.label in bar.over:  # a note that crossed its job's result on the way
                        continue
                    if ev.kind == "started":
                        if bar.started(ev.label):
                            console.print(f"{ev.label}: its worker was lost; running it again")
                    elif ev.kind == "resumed":
                        console.print(f"{ev.label}: resumed from its checkpoint at train round {ev.n}")
                    elif ev.kind == "progress":
                        bar.progress(ev.label, ev.n)
                    elif ev.kind == "done":
                        results[ev.label] = _finish(job, ev.payload)
                        bar.ended(ev.label, ok=True)
                    else:
                        errors.append(job_error(job, ev.payload))
                        console.print(errors[-1])
                        bar.ended(ev.label, ok=False)
        except BaseException:  # stopped (a signal) or failed: no worker trains on, and none is waited for
            backend.stop()
            raise
    backend.close()
    return errors


def _finish(job: Job, summary: dict[str, Any]) -> dict[str, Any]:
    """Write a done job's files (the driver alone writes results); its summary as read back."""
    summary.pop("_timing", None)
    files = summary.pop("_files", None)
    if files is None:
        return summary
    if job.out is not None:
        write_results(job.out, files)
    return json.loads(files["summary.json"])  # the same summary whether run now or read back later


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
