"""The same 12-job sweep three ways (issue #33 item 5): this machine's process pool (2 workers),
Ray with 1 worker and Ray with 2 workers, each on a Ray head this script starts on loopback.
Per job: its own training time, and the scheduling gap on its worker (from the end of the job
before to its start: what a worker waits between jobs). Also the head's start-up time and memory,
the run's makespan, and a scaling estimate for N nodes from the measured figures.

    python benchmarks/bench_cluster.py [--train 1500] [--study-jobs 360 --study-job-seconds 128]
"""

from __future__ import annotations

import argparse
import math
import os
import resource
import secrets
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import machine  # noqa: E402

from sqkf.threads import single_thread_blas  # noqa: E402

single_thread_blas()

from rich.console import Console  # noqa: E402

from learning.training.cluster import RayCluster  # noqa: E402
from learning.training.cluster_local import LocalRayCluster  # noqa: E402
from learning.training.experiment import Protocol  # noqa: E402
from learning.training.runner import JobEvent, LocalPool, run_jobs, seed_jobs  # noqa: E402
from learning.training.variants import learner_config  # noqa: E402
from world.config import WorldConfig  # noqa: E402

RATES = ("0.8", "0.5", "0.3", "0.1")
SEEDS = [0, 1, 2]


class Timed:
    """A backend whose finished jobs' timings are kept (their ``_timing``, from the worker)."""

    def __init__(self, inner: Any) -> None:
        self.inner, self.timings = inner, []

    def start(self, jobs: list[Any]) -> None:
        self.t0 = time.time()
        self.inner.start(jobs)

    def poll(self, timeout: float) -> list[JobEvent]:
        events = self.inner.poll(timeout)
        self.timings += [ev.payload["_timing"] for ev in events if ev.kind == "done"]
        return events

    def stop(self) -> None:
        self.inner.stop()

    def close(self) -> None:
        self.inner.close()


def _tree(root: int) -> dict[int, dict[str, str]]:
    """A process and all its descendants (a Ray head and the workers it starts): pid → /proc status."""
    procs = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                procs[int(entry.name)] = dict(line.split(":", 1) for line in (entry / "status").read_text().splitlines()
                                              if ":" in line)
            except (OSError, ValueError):
                continue
    tree, grew = {root}, True
    while grew:
        more = {pid for pid, st in procs.items() if int(st.get("PPid", 0)) in tree} - tree
        tree |= more
        grew = bool(more)
    return {pid: procs[pid] for pid in tree if pid in procs}


_NAMES: dict[int, str] = {}  # pid → what it ran, seen while it lived (a worker may have exited by the end)


def tree_rss_mb(root: int) -> float:
    tree = _tree(root)
    for pid in tree:
        _NAMES.setdefault(pid, _name(pid))
    return sum(int(st.get("VmRSS", "0 kB").split()[0]) for st in tree.values()) / 1024


def _name(pid: int) -> str:
    try:
        cmd = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
    except OSError:
        return _NAMES.get(pid, str(pid))
    first = cmd[0].decode(errors="replace")
    if first.endswith("python3") or first.endswith("python"):
        first = next((c.decode() for c in cmd[1:] if c and not c.startswith(b"-")), first)
    return Path(first).name


def tree_cpu_s(root: int, skip: set[int] = frozenset()) -> dict[int, float]:
    """CPU seconds (user + system) so far of each process of the tree, but ``skip``."""
    tick = os.sysconf("SC_CLK_TCK")
    out = {}
    for pid in _tree(root):
        if pid in skip:
            continue
        try:
            fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        out[pid] = (int(fields[11]) + int(fields[12])) / tick
    return out


def figures(timed: Timed, makespan: float, workers: int) -> dict[str, float]:
    by_worker: dict[int, list[dict[str, float]]] = {}
    for t in timed.timings:
        by_worker.setdefault(int(t["pid"]), []).append(t)
    gaps, first = [], []
    for runs in by_worker.values():
        runs.sort(key=lambda t: t["began"])
        first.append(runs[0]["began"] - timed.t0)
        gaps += [b["began"] - a["ended"] for a, b in zip(runs, runs[1:])]
    job = [t["ended"] - t["began"] for t in timed.timings]
    return {"job": statistics.median(job), "job_min": min(job), "job_max": max(job),
            "gap": statistics.median(gaps) if gaps else float("nan"), "gap_max": max(gaps) if gaps else float("nan"),
            "first": statistics.median(first), "makespan": makespan,
            "efficiency": sum(job) / workers / makespan}


def run(name: str, backend: Any, jobs: list[Any], workers: int, head: int | None = None) -> dict[str, float]:
    """The jobs on ``backend``, timed; with ``head``, also the CPU its own processes (all but the
    workers that trained) spent meanwhile, as a share of one core."""
    timed = Timed(backend)
    before = tree_cpu_s(head) if head else {}
    driver = resource.getrusage(resource.RUSAGE_SELF)
    t0 = time.perf_counter()
    run_jobs(jobs, workers, show_progress=False, backend=timed, console=Console(file=open(os.devnull, "w")))
    out = figures(timed, time.perf_counter() - t0, workers)
    used = resource.getrusage(resource.RUSAGE_SELF)
    out["driver"] = (used.ru_utime + used.ru_stime - driver.ru_utime - driver.ru_stime) / len(jobs)
    trained = {int(t["pid"]) for t in timed.timings}
    if head:
        after = tree_cpu_s(head, skip=trained)
        spent = {pid: cpu - before.get(pid, 0.0) for pid, cpu in after.items()}
        out["daemons"] = sum(spent.values()) / out["makespan"]
        out["processes"] = len(_tree(head))
        top = sorted(spent.items(), key=lambda kv: -kv[1])[:4]
        out["top"] = ", ".join(f"{_NAMES.get(pid) or _name(pid)} {cpu / out['makespan']:.1%}" for pid, cpu in top)
    print(f"{name:<18} job {out['job']:6.2f} s (min {out['job_min']:.2f}, max {out['job_max']:.2f})   "
          f"gap {out['gap'] * 1000:7.1f} ms (max {out['gap_max'] * 1000:.1f})   first start {out['first']:5.2f} s   "
          f"makespan {out['makespan']:6.1f} s   busy {out['efficiency']:.0%}   driver {out['driver'] * 1000:.0f} ms "
          f"CPU a job" + (f"   Ray's own processes {out['daemons']:.1%} of a core ({out['processes']} processes)"
                          if "daemons" in out else ""), flush=True)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--train", type=int, default=1500, help="training rounds per job")
    ap.add_argument("--study-jobs", type=int, default=360, help="the study of the scaling estimate (η×β×τ, 10 seeds)")
    ap.add_argument("--study-job-seconds", type=float, default=128.0, help="its job (the thesis protocol here)")
    args = ap.parse_args()
    print(f"machine: {machine()}")
    world = WorldConfig()
    cases = [(f"sqkf learning_rate={r}", world, learner_config("sqkf", world.n_robots, learning_rate=float(r)))
             for r in RATES]
    protocol = Protocol(untrained=5, train=args.train, trained=5, checkpoint_every=500)
    results: dict[str, dict[str, float]] = {}
    heads: dict[int, dict[str, float]] = {}
    token = secrets.token_hex(16)  # one for both heads: Ray keeps a process's first
    with tempfile.TemporaryDirectory() as scratch:
        def jobs(tag: str) -> list[Any]:
            return seed_jobs(cases, protocol, SEEDS, Path(scratch) / tag)

        print(f"{len(jobs('x'))} jobs: sqkf, learning_rate {','.join(RATES)} × seeds {SEEDS}, "
              f"{protocol.untrained}+{protocol.train}+{protocol.trained} rounds each")
        results["local pool, 2"] = run("local pool, 2", LocalPool(2), jobs("local"), 2)
        for cpus in (1, 2):
            t0 = time.perf_counter()
            with LocalRayCluster(cpus=cpus, token=token) as head:
                started = time.perf_counter() - t0
                idle = tree_rss_mb(head.proc.pid)
                os.environ.update({k: head.env[k] for k in ("RAY_AUTH_TOKEN", "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER",
                                                           "RAY_USAGE_STATS_ENABLED")})
                backend = RayCluster(head.address)
                peak = [0.0]
                inner_poll = backend.poll

                def sampled(timeout: float, poll: Any = inner_poll, pgid: int = head.proc.pid) -> list[JobEvent]:
                    peak[0] = max(peak[0], tree_rss_mb(pgid))
                    return poll(timeout)

                backend.poll = sampled  # type: ignore[method-assign]
                results[f"ray, {cpus}"] = run(f"ray, {cpus} worker{'s' if cpus > 1 else ''}", backend,
                                              jobs(f"ray{cpus}"), cpus, head.proc.pid)
                heads[cpus] = {"start": started, "idle": idle, "peak": peak[0]}
    for name, r in results.items():
        if "top" in r:
            print(f"{name}: Ray's busiest own processes (share of a core): {r['top']}")
    for cpus, h in heads.items():
        print(f"ray head, {cpus} cpu: started in {h['start']:.1f} s; its processes hold {h['idle']:.0f} MiB idle, "
              f"{h['peak']:.0f} MiB at most while it ran the jobs")
    print("\nscheduling overhead per job (median gap between two jobs on one worker), as a share of a 30 s job:")
    for name, r in results.items():
        print(f"  {name:<16} {r['gap'] * 1000:7.1f} ms = {r['gap'] / 30:.3%}")
    ray2 = results["ray, 2"]
    per_job = args.study_job_seconds + ray2["gap"]
    print(f"\nscaling estimate: {args.study_jobs} jobs of {args.study_job_seconds:.0f} s, 2 workers a node, "
          f"{ray2['gap'] * 1000:.0f} ms a job of scheduling, {ray2['first']:.1f} s to the first start:")
    for nodes in (1, 2, 4, 8, 16, 32):
        waves = math.ceil(args.study_jobs / (2 * nodes))
        hours = (ray2["first"] + waves * per_job) / 3600
        print(f"  {nodes:>3} node{'s' if nodes > 1 else ' '}: {waves:>4} waves, {hours:6.2f} h")
    return 0


if __name__ == "__main__":
    sys.exit(main())
