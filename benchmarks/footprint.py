"""Start-up and footprint beside the thesis's Java RMI system (issues #17, #28), in one run:
our robots' time from spawn to the first step, every process's memory and threads mid-run, and
whether a live robot has a compiler mapped; the RMI anchor's spawn-to-all-registered and its
JVMs' RSS; and the floor under ours: the memory of a bare process as it loads, in turn, what
every robot needs (Python, numpy, Zenoh with a session, pydantic), our robot modules, and then
numba, which a robot no longer loads, for scale.

    python benchmarks/footprint.py --rmi PATH [--robots 3] [--pairs 2]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import machine, process_memory_mb  # noqa: E402
from distributed import threads_of  # noqa: E402
from rmi_anchor import anchor_folder, rmi_run  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent

_STAGES = """
import json, sys
sys.path.insert(0, {benchmarks!r})
from machine import process_memory_mb
import os
pid, out = os.getpid(), []
def stage(name):
    out.append((name, process_memory_mb(pid)))
stage("python")
import numpy, pydantic, msgpack, zenoh
conf = zenoh.Config()
conf.insert_json5("scouting/multicast/enabled", "false")
session = zenoh.open(conf)
stage("+ numpy, pydantic, zenoh session")
import robot_agent.process, learning.learners.sqkf, learning.planning.arbitrator
stage("+ our robot modules (numba loaded: " + ("yes" if "numba" in sys.modules else "no") + ")")
import numba
from kernels.rng import new_state, uniform
uniform(new_state(0))
stage("+ numba and one cached kernel run (not in a robot)")
session.close()
print(json.dumps(out))
"""


def floor_stages() -> list[tuple[str, dict[str, float]]]:
    """The memory of a fresh process after each stage of loading what a robot loads."""
    code = _STAGES.format(benchmarks=str(Path(__file__).resolve().parent))
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120,
                          check=True)
    return [(name, mem) for name, mem in json.loads(done.stdout.strip().splitlines()[-1])]


def first_step_after(log: Path, since: float, deadline: float) -> float:
    """Wall-clock seconds from ``since`` to the env's first step event in its log."""
    while time.time() < deadline:
        if log.exists():
            for line in log.read_text().splitlines():
                if '"StepEvent"' in line:
                    return json.loads(line)["t"] - since
        time.sleep(0.01)
    raise TimeoutError(f"no step within the deadline ({log})")


def steps_logged(log: Path) -> int:
    return log.read_text().count('"StepEvent"') if log.exists() else 0


def ours(n: int) -> dict[str, float]:
    """Spawn of the first robot to the first step, and memory once 300 steps are played."""
    from sqkf.harness import LocalSystem

    with LocalSystem(n, rounds=1, max_steps=100_000, connect_session=False, quiet=True, start_robots=False) as system:
        t_spawn = time.time()
        system.start_robot_processes()
        up = first_step_after(system.event_log, t_spawn, time.time() + 120)
        deadline = time.time() + 120
        while steps_logged(system.event_log) < 300 and time.time() < deadline:
            time.sleep(0.05)
        assert system.env_proc is not None
        env = process_memory_mb(system.env_proc.pid)
        robots = [process_memory_mb(p.pid) for p in system.robot_procs]
        env_threads = threads_of(system.env_proc.pid)
        robot_threads = max(threads_of(p.pid) for p in system.robot_procs)
        compilers = max(mapped_compilers(p.pid) for p in system.robot_procs)
    return {"up_s": up, "env_rss": env["rss"], "env_private": env["private"],
            "robot_rss": statistics.median(r["rss"] for r in robots),
            "robot_pss": statistics.median(r["pss"] for r in robots),
            "robot_private": statistics.median(r["private"] for r in robots),
            "env_threads": env_threads, "robot_threads": robot_threads, "robot_compilers": compilers}


def mapped_compilers(pid: int) -> int:
    """How many numba or llvmlite shared objects a live process has mapped (a robot: none)."""
    with open(f"/proc/{pid}/maps") as fh:
        return len({line.split()[-1] for line in fh if "/numba/" in line or "/llvmlite/" in line})


def rmi(anchor: Path, n: int, work: Path, run: int) -> dict[str, float]:
    """One run of the anchor: spawn of robot 0 to all registered, and its JVMs' RSS."""
    fields = rmi_run(anchor, n, work, run, meas=4, warm=5)
    return {"up_s": fields["up_all_registered_ms"] / 1000, "env_rss": fields["rss_env_kb"] / 1024,
            "robot_rss": fields["rss_robot_med_kb"] / 1024}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--robots", type=int, default=3)
    ap.add_argument("--pairs", type=int, default=2, help="alternations of RMI and ours")
    ap.add_argument("--rmi", default=None, help="the anchor's folder (its run.sh); default $SQKF_RMI_ANCHOR")
    args = ap.parse_args()
    anchor = anchor_folder(args.rmi)
    print(f"machine: {machine()}")
    them: list[dict[str, float]] = []
    us: list[dict[str, float]] = []
    with tempfile.TemporaryDirectory(prefix="rmi-step-") as work:
        for pair in range(args.pairs):
            them.append(rmi(anchor, args.robots, Path(work), pair + 1))
            us.append(ours(args.robots))
            print(f"  pair {pair + 1}: RMI {them[-1]}; ours {us[-1]}", flush=True)

    def med(rows: list[dict[str, float]], key: str) -> float:
        return statistics.median(r[key] for r in rows)

    print(f"\n{args.robots} robots, medians of {args.pairs} alternations:")
    print("| | Java RMI | ours |")
    print("|---|---:|---:|")
    print(f"| spawn → first step (RMI: → all registered), s | {med(them, 'up_s'):.2f} | {med(us, 'up_s'):.2f} |")
    print(f"| env RSS, MB | {med(them, 'env_rss'):.0f} | {med(us, 'env_rss'):.0f} |")
    print(f"| robot RSS, MB | {med(them, 'robot_rss'):.0f} | {med(us, 'robot_rss'):.0f} |")
    print(f"| robot PSS / private, MB | | {med(us, 'robot_pss'):.0f} / {med(us, 'robot_private'):.0f} |")
    print(f"| env private, MB | | {med(us, 'env_private'):.0f} |")
    print(f"| threads: env / most in a robot | | {med(us, 'env_threads'):.0f} / {med(us, 'robot_threads'):.0f} |")
    print(f"| numba / llvmlite objects mapped in a live robot | | {max(u['robot_compilers'] for u in us):.0f} |")
    print("\nthe floor: a fresh process's memory as it loads what a robot loads")
    print("| stage | RSS, MB | private, MB |")
    print("|---|---:|---:|")
    for name, mem in floor_stages():
        print(f"| {name} | {mem['rss']:.0f} | {mem['private']:.0f} |")


if __name__ == "__main__":
    main()
