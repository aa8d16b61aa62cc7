"""An experiment's jobs as Ray tasks: the same jobs, the same files, on a cluster.

Each job (learner × seed × parameter value) is one task asking for one CPU. Everything a job
writes goes through this driver (docs/cluster.md): a worker hands each checkpoint to a
small actor, the job board, which the driver drains and writes to the job's folder, and a
finished task returns its result files, which the driver writes. No node needs a shared path,
and the folder holds the same files, byte for byte, as a local run's. A worker lost mid-job
costs only the rounds since that job's last checkpoint: Ray runs the task again, and it
resumes from the checkpoint the board holds. A worker whose code is not the driver's (another
sqkf, or another numpy, on that machine) refuses its job, naming both (`code_version`): its
numbers could differ from the driver's, silently.

Ray is an optional extra (``pip install 'sqkf[cluster]'``): only ``--cluster`` imports it.
"""

from __future__ import annotations

import functools
import importlib.util
import platform
import socket
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from kernels.loading import BLAS_THREADS, install_numba_hooks, sources_digest
from learning.training.job_files import FolderCheckpoints
from learning.training.runner import Job, JobEvent, train_job

__all__ = ["RayCluster", "ClusterError", "CodeMismatch", "JobBoard", "ray_address", "check_cluster", "code_version",
           "RETRIES"]

RETRIES = 3  # times Ray runs a task again whose worker was lost
_FLUSH = 0.5  # seconds between a worker's progress notes to the board
_ROOT = Path(__file__).resolve().parents[2]
_JOB_PACKAGES = ("protocol", "kernels", "robot_model", "world", "learning")  # what a job's numbers come from


class ClusterError(ValueError):
    """The cluster cannot be used: Ray missing, the address unreachable; said in one line."""


def ray_address(cluster: str) -> str:
    """``auto``, ``ray://HOST:PORT`` (Ray Client) or ``HOST:PORT`` of a head, checked."""
    cluster = cluster.strip()
    if cluster == "auto":
        return cluster
    host, sep, port = cluster.removeprefix("ray://").rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ClusterError(f"--cluster {cluster!r}: expected auto, ray://HOST:PORT or HOST:PORT (e.g. head:6379)")
    return cluster


def check_cluster(cluster: str, timeout: float = 5.0) -> str:
    """The address, once Ray is importable here and the head answers on it: Ray itself waits
    minutes for a head that is not there, and this says so at once, in one line."""
    address = ray_address(cluster)
    if importlib.util.find_spec("ray") is None:
        raise ClusterError("--cluster: Ray is not installed here: pip install 'sqkf[cluster]'")
    if address != "auto":
        host, _, port = address.removeprefix("ray://").rpartition(":")
        try:
            socket.create_connection((host, int(port)), timeout=timeout).close()
        except OSError as exc:
            raise ClusterError(f"--cluster {address}: no Ray head answers there ({exc.strerror or exc}); start one "
                               "with `ray start --head`") from None
    return address


class CodeMismatch(RuntimeError):
    """A worker runs other code than its driver: its job's numbers could differ."""


@functools.lru_cache(maxsize=1)
def code_version() -> str:
    """What a job's numbers depend on, as one string: a digest of the sources of every package a
    job runs, numpy's version and Python's."""
    sources = sorted(path for package in _JOB_PACKAGES for path in (_ROOT / package).rglob("*.py"))
    return f"sources {sources_digest(sources, _ROOT)}, numpy {np.__version__}, Python {platform.python_version()}"


def _check_code(driver: str) -> None:
    here = code_version()
    if here != driver:
        import ray

        raise CodeMismatch(f"the worker on {ray.util.get_node_ip_address()} runs other code than the driver ({here}, "
                           f"where the driver has {driver}): install the same sqkf, numpy and Python on every "
                           "machine of the cluster")


class JobBoard:
    """What the workers tell the driver, held where a lost worker cannot take it along: each
    job's latest checkpoint, and the notes (started, resumed, progress, checkpoints) not yet
    drained. Runs as a Ray actor; a plain class, so that its rules are tested without Ray."""

    def __init__(self) -> None:
        self.latest: dict[str, bytes] = {}
        self.notes: list[tuple[str, str, int, Any]] = []

    def seed(self, label: str, data: bytes) -> None:
        """A checkpoint the driver found in the job's folder (a run started again)."""
        self.latest[label] = data

    def load(self, label: str) -> bytes | None:
        return self.latest.get(label)

    def save(self, label: str, data: bytes) -> None:
        self.latest[label] = data
        self.notes.append(("checkpoint", label, 0, data))

    def forget(self, label: str) -> None:
        """A job that ended: its checkpoint need not be kept (a study holds hundreds of them)."""
        self.latest.pop(label, None)

    def note(self, kind: str, label: str, n: int) -> None:
        self.notes.append((kind, label, n, None))

    def drain(self) -> list[tuple[str, str, int, Any]]:
        notes, self.notes = self.notes, []
        return notes


class _BoardCheckpoints:
    """A worker's checkpoints, kept by the board (and so by the driver). Its calls wait in a thread
    of their own: a task blocked in ``ray.get`` on its main thread lends its CPU to the next task
    (Ray's rule against deadlock), which would then train beside it on a core it does not have."""

    def __init__(self, board: Any, label: str) -> None:
        self.board, self.label = board, label
        self.where = f"the checkpoint of {label} (from its folder, by the driver)"
        self.calls = ThreadPoolExecutor(max_workers=1, thread_name_prefix="board")

    def _call(self, method: Any, *args: Any) -> Any:
        import ray

        return self.calls.submit(lambda: ray.get(method.remote(self.label, *args))).result()

    def load(self) -> bytes | None:
        return self._call(self.board.load)

    def save(self, data: bytes) -> None:
        self._call(self.board.save, data)  # kept before training goes on

    def close(self) -> None:
        self.calls.shutdown()


def _run_job(board: Any, driver_code: str, label: str, world: dict[str, Any], learner: dict[str, Any], protocol: Any,
             bounds: list[int | None] | None) -> dict[str, Any]:
    """One job in a Ray worker, if the worker runs the driver's code; progress goes to the board
    at most every ``_FLUSH`` s."""
    _check_code(driver_code)
    install_numba_hooks()  # numba loads in the worker as in every process `sqkf` starts
    pending = {"n": 0, "at": time.monotonic()}

    def note(kind: str, n: int) -> None:
        if kind != "progress":
            board.note.remote(kind, label, n)
            return
        pending["n"] += n
        if time.monotonic() - pending["at"] >= _FLUSH:
            board.note.remote("progress", label, pending["n"])
            pending.update(n=0, at=time.monotonic())

    checkpoints = _BoardCheckpoints(board, label)
    try:
        summary = train_job(label, world, learner, protocol, bounds, checkpoints, note)
    finally:
        checkpoints.close()
    if pending["n"]:
        board.note.remote("progress", label, pending["n"])
    return summary


class RayCluster:
    """The Ray cluster at ``address`` as a backend of `learning.training.runner.run_jobs`."""

    def __init__(self, address: str) -> None:
        self.address = check_cluster(address)  # no Ray, a bad address, no head: said here, before any work
        self.refs: dict[Any, str] = {}
        self.jobs: dict[str, Job] = {}

    def _connect(self) -> Any:
        import ray

        host = self.address.removeprefix("ray://").rpartition(":")[0]
        local = {"_node_ip_address": "127.0.0.1"} if host in ("127.0.0.1", "localhost") else {}
        try:
            ray.init(address=self.address, logging_level="ERROR", log_to_driver=False,
                     runtime_env={"env_vars": BLAS_THREADS}, **local)
        except Exception as exc:  # noqa: BLE001 - Ray's many ways of not finding a cluster, in one line
            said = " ".join(str(exc).split())[:400] or type(exc).__name__  # Ray's reason, in one line
            raise ClusterError(f"--cluster {self.address}: cannot join the Ray cluster ({said})") from None
        return ray

    def start(self, jobs: list[Job]) -> None:
        ray = self._connect()
        from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

        here = NodeAffinitySchedulingStrategy(ray.get_runtime_context().get_node_id(), soft=True)
        self.board = ray.remote(num_cpus=0, scheduling_strategy=here)(JobBoard).remote()
        task = ray.remote(num_cpus=1, max_retries=RETRIES, retry_exceptions=False)(_run_job)
        self.jobs = {j.label: j for j in jobs}
        # a run started again: each job goes on from the checkpoint in its folder, on the board before any task asks
        ray.get([self.board.seed.remote(j.label, data) for j in jobs
                 if j.out is not None and (data := FolderCheckpoints(j.out).load()) is not None])
        code = code_version()
        self.refs = {task.options(name=f"sqkf job {j.label}").remote(self.board, code, *j.args()): j.label
                     for j in jobs}
        self._ray = ray

    def poll(self, timeout: float) -> list[JobEvent]:
        ray = self._ray
        ready, _ = ray.wait(list(self.refs), num_returns=len(self.refs), timeout=timeout, fetch_local=False)
        events = []
        for kind, label, n, data in ray.get(self.board.drain.remote()):
            if kind == "checkpoint":
                if self.jobs[label].out is not None:
                    FolderCheckpoints(self.jobs[label].out).save(data)  # a driver started again resumes from it
            else:
                events.append(JobEvent(kind, label, n))
        for ref in ready:
            label = self.refs.pop(ref)
            self.board.forget.remote(label)
            try:
                summary = ray.get(ref)
                events.append(JobEvent("done", label, payload=summary))
            except ray.exceptions.RayTaskError as exc:  # the job's own error, as it was raised
                cause = exc.cause if getattr(exc, "cause", None) is not None else exc
                events.append(JobEvent("failed", label, payload=f"{type(cause).__name__}: {cause}"))
            except ray.exceptions.RayError as exc:  # its worker lost more than RETRIES times, or its node
                events.append(JobEvent("failed", label, payload=f"{type(exc).__name__} after {RETRIES} retries"))
        return events

    def stop(self) -> None:
        """Cancel every job still queued or running; the checkpoints are in their folders."""
        ray = getattr(self, "_ray", None)
        if ray is None:
            return
        for ref in self.refs:
            ray.cancel(ref, force=True)
        self.close()

    def close(self) -> None:
        if getattr(self, "_ray", None) is not None:
            self._ray.shutdown()
