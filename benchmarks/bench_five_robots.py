"""Five-robot SQKF's memory through a training run (issue #32 item 4): the peak RSS of a
process that trains a 5-robot team, for each way of holding the entry filters (``--runs``:
kalman_storage/dtype, the dtype holding the covariance blocks and the Q tables), each in a
process of its own, beside the same process that only imports the trainer (the baseline,
measured in the same run). Every ``--chunk`` rounds a run prints its RSS so far. A short run
of each first fills numba's cache, so that no run's peak is the compiler's.

    python benchmarks/bench_five_robots.py [--rounds 10000] [--seed 0]
        [--runs auto/float32,covariance/float32] [--chunk 1000] [--checkpoint PREFIX]

The full run takes longer than a working session on a two-core machine; with ``--checkpoint`` it
is written every chunk (by a forked copy of the process, so the checkpoint's copies are not the
measured peak) and a second invocation goes on from there, its peak counted after the load.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import machine  # noqa: E402

_CHILD = """
import ctypes, gc, json, os, sys, time
from pathlib import Path
import numpy as np
from sqkf.threads import single_thread_blas
single_thread_blas()
sys.path.insert(0, {bench!r})
from machine import peak_rss_mb, reset_peak_rss, rss_parts_mb
from world.config import WorldConfig
from learning.training.checkpoint import read_checkpoint, write_checkpoint
from learning.training.experiment import resume_training, run_training, training_arrays
from learning.training.trainer import make_trainer
from learning.training.variants import learner_config
from learning.learners.entry_filter import ef_nbytes
from learning.learners.entry_info import ei_nbytes
rounds, seed, storage, dtype, chunk, path = {rounds}, {seed}, {storage!r}, {dtype!r}, {chunk}, {checkpoint!r}
if rounds == 0:
    print(json.dumps({{"rss": peak_rss_mb(), **rss_parts_mb()}}))
    raise SystemExit
cfg = learner_config("sqkf", 5, kalman_storage=storage, kalman_dtype=dtype, table_dtype=dtype)
trainer = make_trainer(WorldConfig(n_robots=5), cfg, seed=seed)
fingerprint = json.dumps({{"bench": "five robots", "seed": seed, "learner": cfg.model_dump()}}, sort_keys=True)
done, before, earlier = [], 0.0, 0.0  # rounds done, peak RSS and seconds of the processes before this one
if path and Path(path).exists():
    data = read_checkpoint(Path(path))
    got = resume_training(trainer, data, fingerprint, seed)
    if got is not None:
        done, before, earlier = got, float(data["peak_rss"]), float(data["seconds"])
    del data, got
    gc.collect()
    ctypes.CDLL("libc.so.6").malloc_trim(0)
    if done and not reset_peak_rss():
        raise SystemExit("resuming needs a peak RSS that can be started again (Linux's clear_refs)")
    print(json.dumps({{"resumed": len(done)}}), flush=True)
t0 = time.perf_counter()
writer = 0

def peak():
    return max(before, peak_rss_mb())

def save(done, seconds):
    # written by a forked copy (this process holds no Zenoh session, nor threads of its own), so the
    # checkpoint's copies of the filters are that copy's memory, not the measured process's
    global writer
    wait()
    writer = os.fork()
    if writer == 0:
        code = 1
        try:
            write_checkpoint(Path(path), training_arrays(trainer, fingerprint, done, peak_rss=np.array(peak()),
                                                         seconds=np.array(seconds)))
            code = 0
        finally:
            os._exit(code)

def wait():
    global writer
    if writer:
        _, status = os.waitpid(writer, 0)
        writer = 0
        if status:
            raise SystemExit(f"the checkpoint writer failed ({{status}})")

def report(done):
    team = trainer.team
    filters = sum(ei_nbytes(team.eis[i]) if team.forms[i] else ef_nbytes(team.efs[i]) for i in range(5))
    seconds = earlier + time.perf_counter() - t0
    print(json.dumps({{"rounds": len(done), "rss": peak(), "seconds": seconds,
                      "steps": sum(r.steps for r in done),
                      "reached": sum(r.reached for r in done[-500:]) / min(500, len(done)),
                      "filter_mb": filters / 2 ** 20, **rss_parts_mb()}}), flush=True)
    if path:
        save(done, seconds)

final = run_training(trainer, rounds, on_chunk=report, chunk=chunk, done=done)
if len(final) % chunk or len(final) == len(done):  # a last part-chunk, or a run already whole when resumed
    report(final)
wait()
"""


def measure(rounds: int, seed: int, storage: str, dtype: str, chunk: int,
            checkpoint: Path | None = None) -> dict[str, float]:
    """The run's last report; each report is printed as it comes. With ``checkpoint`` the run
    goes on from that file if it holds this run's rounds, and writes it every ``chunk`` rounds."""
    code = _CHILD.format(bench=str(Path(__file__).resolve().parent), rounds=rounds, seed=seed, storage=storage,
                         dtype=dtype, chunk=chunk, checkpoint=str(checkpoint) if checkpoint else "")
    got: dict[str, float] = {}
    with subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True) as child:
        assert child.stdout is not None
        for line in child.stdout:
            got = json.loads(line)
            if "resumed" in got:
                print(f"  {storage}/{dtype}: resumed from {checkpoint} at {got['resumed']:,} rounds", flush=True)
            elif rounds and got["rounds"] < rounds:
                held = (f"; now {got['anon_mb']:.0f} MiB anonymous, {got['file_mb']:.0f} MiB of mapped files"
                        if "anon_mb" in got else "")
                print(f"  {storage}/{dtype}: {got['rounds']:,} rounds, {got['rss']:.0f} MiB peak RSS so far "
                      f"({got['filter_mb']:.0f} MiB in the filters), {got['seconds']:.0f} s{held}", flush=True)
    if child.returncode:
        raise SystemExit(f"the {storage}/{dtype} run failed ({child.returncode})")
    return got


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=10_000, help="training rounds (the thesis's full run: 10,000)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--runs", default="auto/float32,covariance/float32",
                    help="kalman_storage/dtype of each run, in turn (dtype: the covariance blocks and the Q tables)")
    ap.add_argument("--chunk", type=int, default=1000, help="rounds between reports of a run's RSS so far")
    ap.add_argument("--checkpoint", type=Path, default=None, metavar="PREFIX",
                    help="keep each run's state in PREFIX.<storage>-<dtype>.ckpt every --chunk rounds, and go on "
                         "from it when run again: the full run outlasts a session (its peak is the largest of "
                         "its processes', each counted after its checkpoint is loaded)")
    args = ap.parse_args()
    print(machine())
    base = measure(0, args.seed, "auto", "float64", args.chunk)
    files = f" ({base['file_mb']:.0f} MiB of it mapped files)" if "file_mb" in base else ""
    print(f"baseline (imports only): {base['rss']:.0f} MiB peak RSS{files}")
    for run in args.runs.split(","):
        storage, dtype = run.split("/")
        measure(2, args.seed, storage, dtype, args.chunk)  # numba compiles (and caches) its kernels: not the run's peak
        ckpt = None if args.checkpoint is None else Path(f"{args.checkpoint}.{storage}-{dtype}.ckpt")
        got = measure(args.rounds, args.seed, storage, dtype, args.chunk, ckpt)
        print(f"5 robots, {args.rounds:,} rounds, filters {storage}, blocks and tables {dtype}: {got['rss']:.0f} MiB "
              f"peak RSS ({got['filter_mb']:.0f} MiB in the filters), {got['steps']:,} steps in {got['seconds']:.0f} s, "
              f"last 500 rounds {got['reached']:.1%} reached"
              + (f"; at the end {got['anon_mb']:.0f} MiB anonymous, {got['file_mb']:.0f} MiB of mapped files"
                 if "anon_mb" in got else ""), flush=True)


if __name__ == "__main__":
    main()
