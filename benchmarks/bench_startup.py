"""CPU a process spends starting (issue #30): `sqkf env` from spawn to its READY line and `sqkf robot`
to its options read, as they start now (only their own command's parser; numba without its BLAS
probe) beside the baseline in the same run (every command's parser built, and scipy.linalg loaded
as numba's probe loaded it), alternated, medians of ``--pairs`` pairs.

    python benchmarks/bench_startup.py [--pairs 7]
"""

from __future__ import annotations

import argparse
import resource
import statistics
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import machine  # noqa: E402

ENV = ["env", "--listen", "tcp/127.0.0.1:0", "--robots", "3", "--world", "bench-startup"]
ROBOT = ["robot", "--id", "0", "--help"]
# the baselines: what each start did before, ahead of the same launch (a robot never loaded numba)
EVERY_PARSER = "import sqkf.cli\nsqkf.cli.build_parser()\n"
PROBED = "import scipy.linalg\n"


def _cpu_of(args: list[str], before: str, until_line: bool) -> float:
    """CPU seconds (user + system) of one child that starts ``sqkf args``: until its first line
    (an env's READY), then stopped, or until it exits."""
    code = f"import sys\n{before}from sqkf.launch import launch\nsys.argv = ['sqkf', *{args!r}]\nlaunch()\n"
    start = resource.getrusage(resource.RUSAGE_CHILDREN)
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    assert proc.stdout is not None
    if until_line:
        line = proc.stdout.readline()
        if not line.startswith("READY"):
            raise RuntimeError(f"sqkf {args[0]} did not start: {line!r}")
        proc.terminate()
    proc.communicate(timeout=60)
    end = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (end.ru_utime + end.ru_stime) - (start.ru_utime + start.ru_stime)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=7, help="alternated pairs of starts per command")
    args = ap.parse_args()
    print(machine())
    for name, argv, before, until_line in (("sqkf env, spawn to READY", ENV, PROBED + EVERY_PARSER, True),
                                           ("sqkf robot --help", ROBOT, EVERY_PARSER, False)):
        now, base = [], []
        for _ in range(args.pairs):
            base.append(_cpu_of(argv, before, until_line))
            now.append(_cpu_of(argv, "", until_line))
        print(f"{name}: {statistics.median(now):.2f} s of CPU now, {statistics.median(base):.2f} s baseline "
              f"(medians of {args.pairs}; now {min(now):.2f}–{max(now):.2f}, baseline {min(base):.2f}–{max(base):.2f})")


if __name__ == "__main__":
    main()
