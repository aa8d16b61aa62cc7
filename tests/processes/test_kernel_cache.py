"""`python -m sqkf.kernel_cache` (what `make test` runs first) fills numba's cache with every kernel
the processes use, so that processes started in parallel load them and none compiles its own."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_after_the_warm_up_no_process_of_a_run_or_an_experiment_compiles_a_kernel(tmp_path):
    """numba says `data saved` for each kernel it compiles into the cache (NUMBA_DEBUG_CACHE): after
    the warm-up, into a cache of its own, `sqkf train` (SQKF with §2.5's planner) and `sqkf experiment
    compare` (every learner, with the optimal bound) say it of none."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"), "NUMBA_DEBUG_CACHE": "1", "COLUMNS": "120"}
    warm = subprocess.run([sys.executable, "-m", "sqkf.kernel_cache"], env=env, capture_output=True, text=True,
                          timeout=600)
    assert warm.returncode == 0, warm.stderr
    assert "data saved" in warm.stdout + warm.stderr  # it did compile, into the fresh cache
    runs = [["train", "--rounds", "3", "--max-steps", "200", "--out", str(tmp_path / "team.npz")],
            ["experiment", "compare", "--untrained", "1", "--train", "1", "--trained", "1", "--max-steps", "60",
             "--out", str(tmp_path / "out"), "--quiet", "--no-figures", "--optimal", "1"]]
    for args in runs:
        done = subprocess.run([sys.executable, "-m", "sqkf", *args], env=env, capture_output=True, text=True,
                              timeout=600)
        assert done.returncode == 0, done.stderr[-2000:]
        compiled = [line for line in (done.stdout + done.stderr).splitlines() if "data saved" in line]
        assert compiled == [], (args[0], compiled)
