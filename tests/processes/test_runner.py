"""The experiment runner's worker processes end with their parent, so a killed
experiment leaves nothing training in the background."""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

from waiting import wait_until


def children_of(pid: int) -> list[int]:
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(entry.name))
    return out


def alive(pid: int) -> bool:
    try:
        state = (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def test_workers_exit_when_the_experiment_is_killed(tmp_path: Path):
    cmd = [sys.executable, "-m", "sqkf", "experiment", "thesis", "--learners", "team", "--untrained", "0",
           "--train", "1000000", "--trained", "0", "--jobs", "1", "--quiet", "--out", str(tmp_path)]
    parent = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        assert wait_until(lambda: len(children_of(parent.pid)) >= 1, 60), "no worker started"
        assert wait_until(lambda: (tmp_path / "thesis" / "team").exists(), 60), "worker did not start training"
        workers = children_of(parent.pid)
        parent.send_signal(signal.SIGKILL)
        parent.wait(10)
        assert wait_until(lambda: not any(alive(w) for w in workers), 20), "workers outlived their parent"
    finally:
        if parent.poll() is None:
            parent.kill()
