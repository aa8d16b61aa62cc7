"""Distributed steps per second: the env and each robot as its own process, measured from the
env's own event times (read at the end), with each process's CPU per step and its threads
sampled from /proc in a window of the steady state, as the RMI anchor samples its JVMs."""

from __future__ import annotations

import os
import statistics
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from sqkf.harness import LocalSystem

__all__ = ["Run", "steps_per_second", "run_distributed", "cpu_seconds", "threads_of"]

TICK = os.sysconf("SC_CLK_TCK")


@dataclass(frozen=True)
class Run:
    """One distributed run: its steady rate, and per process its CPU per step and threads."""

    rate: float  # steps/s after the warm-up, from the env's event times
    steps: int
    env_cpu_us: float  # per step, in the sampled window
    robot_cpu_us: float  # per step, median of the robots
    total_cpu_us: float  # per step, every process
    env_threads: int
    robot_threads: int  # the most any robot had

    @property
    def columns(self) -> str:
        return (f"{self.env_cpu_us:.0f} / {self.robot_cpu_us:.0f} / {self.total_cpu_us:.0f} µs, "
                f"threads {self.env_threads} / {self.robot_threads}")


def cpu_seconds(pid: int) -> float:
    """User + system CPU of a live process, from /proc/<pid>/stat; ProcessLookupError once it has
    ended (a process that exited and was not yet waited for is a zombie, its /proc still there)."""
    with open(f"/proc/{pid}/stat") as fh:
        fields = fh.read().rpartition(")")[2].split()
    if fields[0] in ("Z", "X"):
        raise ProcessLookupError(pid)
    return (int(fields[11]) + int(fields[12])) / TICK  # utime, stime (fields 14, 15)


def threads_of(pid: int) -> int:
    return len(os.listdir(f"/proc/{pid}/task"))


class _StepCount:
    """Steps in the env's event log so far, reading only what was appended since the last look."""

    def __init__(self, log: Path) -> None:
        self.log, self.at, self.steps = log, 0, 0

    def __call__(self) -> int:
        if self.log.exists():
            with open(self.log, "rb") as fh:
                fh.seek(self.at)
                data = fh.read()
            end = data.rfind(b"\n") + 1
            self.at += end
            self.steps += data[:end].count(b'"StepEvent"')
        return self.steps


def _sample(count: _StepCount, pids: list[int]) -> tuple[int, list[float]] | None:
    """(steps so far, each process's CPU s), or None once any of them has ended."""
    try:
        return count(), [cpu_seconds(p) for p in pids]
    except (FileNotFoundError, ProcessLookupError):  # a robot finished its rounds and left
        return None


def _window(count: _StepCount, pids: list[int], start: int, end: int,
            timeout: float = 600) -> tuple[tuple[int, list[float]], tuple[int, list[float]], list[int]] | None:
    """The samples at ``start`` steps and at ``end`` steps, or at the last moment every process
    was still running (a round that reached the goal early ends the run sooner); and each
    process's threads at the first."""
    deadline = time.monotonic() + timeout
    first = last = None
    threads: list[int] = []
    while time.monotonic() < deadline:
        now = _sample(count, pids)
        if now is None:
            break
        if first is None and now[0] >= start:
            try:
                threads = [threads_of(p) for p in pids]
            except (FileNotFoundError, ProcessLookupError):
                break
            first = now
        last = now
        if now[0] >= end:
            break
        time.sleep(0.05)
    return (first, last, threads) if first is not None and last is not None and last[0] > first[0] else None


def run_distributed(n_robots: int, learner: str, rounds: int, max_steps: int, warmup: int,
                    observers: Sequence[Sequence[str]] = (), robot_args: Sequence[str] = ()) -> Run:
    """A run of ``rounds`` × ``max_steps``; CPU and threads sampled from step ``warmup`` to 80 %
    of the steps after it (before any robot can have finished and left)."""
    with LocalSystem(n_robots, learner=learner, rounds=rounds, max_steps=max_steps, connect_session=False,
                     observers=observers, robot_args=robot_args, quiet=True) as system:
        assert system.env_proc is not None
        pids = [system.env_proc.pid, *(p.pid for p in system.robot_procs)]
        count = _StepCount(system.event_log)
        window = _window(count, pids, warmup, warmup + int(0.8 * (rounds * max_steps - warmup)))
        system.wait_robots(1800)
        times = [row["t"] for row in system.event_rows("StepEvent")]
    warm = times[warmup:]
    rate = (len(warm) - 1) / (warm[-1] - warm[0]) if len(warm) > 1 else 0.0
    if window is None:
        raise RuntimeError(f"{n_robots} robots: the run ended before a window of steps could be sampled")
    (s0, c0), (s1, c1), threads = window
    per_step = [(b - a) / (s1 - s0) * 1e6 for a, b in zip(c0, c1)]
    return Run(rate, len(warm), per_step[0], statistics.median(per_step[1:]), sum(per_step), threads[0],
               max(threads[1:]))


def steps_per_second(n_robots: int, learner: str, rounds: int, max_steps: int, warmup: int,
                     observers: Sequence[Sequence[str]] = (), robot_args: Sequence[str] = ()) -> tuple[float, int]:
    """(steady-state steps/s after ``warmup`` steps, steps measured)."""
    run = run_distributed(n_robots, learner, rounds, max_steps, warmup, observers, robot_args)
    return run.rate, run.steps
