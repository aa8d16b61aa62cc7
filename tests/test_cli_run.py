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


def test_the_main_job_trains_first_and_every_distributed_round_reaches_the_goal():
    """The README's main job (§6.4: tables trained in simulation, loaded into the robots):
    `sqkf run` trains the SQKF team in-process, then every round the separate robot
    processes play on new layouts reaches the goal (Fig 4.3: about 300 steps after training)."""
    out = subprocess.run([sys.executable, "-m", "robot_agent.cli", "run", "--seed", "0"], capture_output=True,
                         text=True, timeout=600, env={**os.environ, "COLUMNS": "120"})
    assert out.returncode == 0, out.stderr
    assert "trained 1000 rounds" in out.stdout and "robot exit codes [0, 0, 0]" in out.stdout
    rows = re.findall(r"│\s+(\d+) │\s+(\d+) │\s+(yes|no) │", out.stdout)
    assert len(rows) == 2 and all(reached == "yes" for _, _, reached in rows)
    assert all(int(steps) < 1000 for _, steps, _ in rows)
