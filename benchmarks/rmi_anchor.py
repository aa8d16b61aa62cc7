"""One run of the thesis's Java RMI step protocol (the anchor: a folder with its ``run.sh``, named
by ``--rmi`` or ``SQKF_RMI_ANCHOR``), for the benchmarks that measure us beside it: its result
line's fields as numbers."""

from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path

__all__ = ["anchor_folder", "rmi_run"]


def anchor_folder(given: str | None) -> Path:
    """The anchor's folder: ``given``, else $SQKF_RMI_ANCHOR; it must hold ``run.sh``."""
    folder = given or os.environ.get("SQKF_RMI_ANCHOR")
    if not folder:
        raise SystemExit("the RMI anchor: pass --rmi PATH (its folder, with run.sh) or set SQKF_RMI_ANCHOR")
    if not (Path(folder) / "run.sh").is_file():
        raise SystemExit(f"the RMI anchor: {folder} has no run.sh")
    return Path(folder)


def rmi_run(anchor: Path, n: int, work: Path, run: int, meas: int, warm: int | None = None) -> dict[str, float]:
    """Run the anchor once at ``n`` robots (builds and logs in ``work``, ``meas`` s timed window after
    its warm-up) and return every ``key=number`` of its ``N=<n> run=<run>`` line."""
    env = {**os.environ, "RMI_WORK": str(work), "RUNS": "1", "FIRST_RUN": str(run), "MEAS": str(meas)}
    if warm is not None:
        env["WARM"] = str(warm)
    done = subprocess.run(["bash", str(anchor / "run.sh"), str(n)], capture_output=True, text=True, env=env,
                          timeout=600, check=False)
    line = re.search(rf"^N={n} run={run} .*$", done.stdout, re.MULTILINE)
    if line is None:
        raise RuntimeError(f"rmi anchor, {n} robots: no result\n{done.stdout[-1500:]}{done.stderr[-1500:]}")
    return {k: float(v) for k, v in re.findall(r"(\w+)=([0-9.]+)(?=\s|$)", line.group(0))}
