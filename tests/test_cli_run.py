"""`sqkf run`, the README's main command (issue #3 item 5): the env and N robots as
separate OS processes over Zenoh on loopback, K rounds of the step protocol (DESIGN §5),
and a per-round summary."""

from __future__ import annotations

import os
import re
import subprocess
import sys


def test_sqkf_run_plays_the_rounds_in_separate_processes_and_prints_a_summary():
    """§6.3: env and robots as separate processes; each of the K rounds ends at the goal or the step cap."""
    out = subprocess.run([sys.executable, "-m", "robot_agent.cli", "run", "--rounds", "2", "--max-steps", "30",
                          "--seed", "5"], capture_output=True, text=True, timeout=300,
                         env={**os.environ, "COLUMNS": "120"})
    assert out.returncode == 0, out.stderr
    assert "robot exit codes [0, 0, 0]" in out.stdout
    rows = re.findall(r"│\s+(\d+) │\s+(\d+) │\s+(yes|no) │", out.stdout)
    assert [r[0] for r in rows] == ["0", "1"]
    for _, steps, reached in rows:
        assert 1 <= int(steps) <= 30
        assert reached == "yes" or int(steps) == 30
