"""`sqkf run`, the README's main command (issue #3 item 5): the env and N robots as
separate OS processes over Zenoh on loopback, K rounds of the step protocol (docs/architecture.md §5),
and a per-round summary."""

from __future__ import annotations

import os
import re
import subprocess
import sys

import pytest


SUMMARY_ROW = r"│\s+(\d+) │\s+(\d+) │\s+(yes|no) │"


def _sqkf_run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "sqkf", "run", *args], capture_output=True, text=True, timeout=600,
                          env={**os.environ, "COLUMNS": "120"})


# the tests of the one short run go to one worker together (`make test` hands out groups whole), so it runs once
ON_THE_SHORT_RUN = pytest.mark.xdist_group("short-run")


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    """One short `sqkf run` with every output it has (summary, live line, --save, --record), which
    the tests below read in turn, instead of one run each."""
    folder = tmp_path_factory.mktemp("run")
    tables, rec = folder / "team.npz", folder / "run.mcap"
    out = _sqkf_run("--train", "20", "--rounds", "2", "--max-steps", "30", "--seed", "5", "--save", str(tables),
                    "--record", str(rec))
    assert out.returncode == 0, out.stdout + out.stderr
    return out, tables, rec


@ON_THE_SHORT_RUN
def test_sqkf_run_plays_the_rounds_in_separate_processes_and_prints_a_summary(short_run):
    """§6.3: env and robots as separate processes; each of the K rounds ends at the goal or the step cap."""
    out, _, _ = short_run
    assert "robot exit codes [0, 0, 0]" in out.stdout
    rows = re.findall(SUMMARY_ROW, out.stdout)
    assert [r[0] for r in rows] == ["0", "1"]
    for _, steps, reached in rows:
        assert 1 <= int(steps) <= 30
        assert reached == "yes" or int(steps) == 30


@pytest.mark.long
def test_the_main_job_trains_first_and_every_distributed_round_reaches_the_goal():
    """The README's main job (§6.4: tables trained in simulation, loaded into the robots):
    `sqkf run` trains the SQKF team in-process, then every round the separate robot
    processes play on new layouts reaches the goal (Fig 4.3: about 300 steps after training)."""
    out = _sqkf_run("--seed", "0")  # `make run`, with a seed
    assert out.returncode == 0, out.stderr
    assert "trained 1000 rounds" in out.stdout and "robot exit codes [0, 0, 0]" in out.stdout
    rows = re.findall(SUMMARY_ROW, out.stdout)
    assert len(rows) == 2 and all(reached == "yes" for _, _, reached in rows)
    assert all(int(steps) < 1000 for _, steps, _ in rows)


def test_the_live_line_follows_round_step_and_the_rounds_reward():
    """`sqkf run` is not silent while it plays: its line shows the round, the step and the
    reward summed over the round so far (eq 3.15's global reward, step by step)."""
    from sqkf.run import LiveLine

    line = LiveLine(rounds=2)

    def step(r: int, k: int, reward: float) -> dict:
        return {"schema": "StepEvent", "data": {"round": r, "step": k, "reward": reward}}

    line.add([step(0, 0, 0.5), step(0, 1, -0.25), step(0, 2, 1.0)])
    assert "round 1/2, step 3," in line.text() and "reward so far +1.25" in line.text()
    line.add([{"schema": "RoundEvent", "data": {}}, step(1, 0, 0.125)])
    assert "round 2/2, step 1," in line.text() and "reward so far +0.12" in line.text()
    assert "(1 rounds done)" in line.text()


@ON_THE_SHORT_RUN
def test_sqkf_run_ends_with_the_live_lines_last_state(short_run):
    """Written to a file (no terminal), the live line is printed once, as the run ended."""
    out, _, _ = short_run
    assert re.search(r"playing: round 2/2, step 30, \d+ steps/s, reward so far [+-]\d+\.\d\d \(2 rounds done\)\n",
                     out.stdout)
    assert out.stdout.count("playing: ") == 1


@ON_THE_SHORT_RUN
def test_sqkf_run_saves_what_it_trained_and_records_what_it_played(short_run):
    """`sqkf run --save FILE --record FILE.mcap` (issue #29 item 5): the tables the robots
    loaded (§6.4), loadable by `sqkf robot --tables`, and the run's traffic, readable by `info`."""
    from learning.learners.persistence import read_metadata
    from observer.topics import recording_info

    out, tables, rec = short_run
    meta = read_metadata(tables)
    assert meta["rounds_trained"] == 20 and meta["variant"] == "sqkf+planner"
    info = recording_info(rec)
    assert info.rounds == 2 and 2 <= info.steps <= 60
    assert f"recorded to {rec}" in out.stdout and f"tables written to {tables}" in out.stdout
