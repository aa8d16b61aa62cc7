"""Does watching slow the system? Distributed SQKF steps/s (3 robots, each its own
process) with nothing attached, with `sqkf monitor`, and with the monitor and
`sqkf record` (issue #4), alternated so drift in the machine's load hits every case.

    python benchmarks/bench_monitor.py [--repeats 3]
"""

from __future__ import annotations

from sqkf.threads import single_thread_blas

single_thread_blas()

import argparse  # noqa: E402
import os  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from distributed import steps_per_second  # noqa: E402
from machine import machine  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--steps", type=int, default=500)
    args = ap.parse_args()
    print(f"machine: {machine()}")
    # the monitor draws as in a 120-column terminal although its output goes to a file
    os.environ.update(FORCE_COLOR="1", COLUMNS="120", LINES="60")
    with tempfile.TemporaryDirectory() as tmp:
        cases = {
            "nothing attached (baseline)": [],
            "sqkf monitor": [["monitor"]],
            "sqkf monitor + sqkf record": [["monitor"], ["record", str(Path(tmp) / "r.mcap")]],
            "sqkf record": [["record", str(Path(tmp) / "r2.mcap")]],
        }
        rates: dict[str, list[float]] = {name: [] for name in cases}
        for _ in range(args.repeats):
            for name, observers in cases.items():
                rates[name].append(steps_per_second(3, "sqkf", args.rounds, args.steps, 50, observers)[0])
    base = statistics.median(rates["nothing attached (baseline)"])
    for name, r in rates.items():
        med = statistics.median(r)
        print(f"{name:<30} median {med:6.0f} steps/s  runs {', '.join(f'{x:.0f}' for x in r)}  "
              f"({med / base - 1:+.1%} vs baseline)")


if __name__ == "__main__":
    main()
