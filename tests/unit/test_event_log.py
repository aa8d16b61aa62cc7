"""The env's event log as its memory across a restart (issue #31): where an env started on a log
goes on, and a log whose last line a crash cut short."""

from __future__ import annotations

import json
from pathlib import Path

from env_service.event_log import EventLog, read_rows, resume_point


def _step(round_index: int, step: int) -> dict:
    return {"round": round_index, "step": step, "actions": [0, 1, 2]}


def test_an_env_on_a_log_goes_on_after_the_last_round_it_holds_and_keeps_that_rounds_steps(tmp_path: Path):
    path = tmp_path / "events.jsonl"
    log = EventLog(path, run="a1")
    for r, k in ((0, 0), (0, 1), (1, 0), (1, 1), (1, 2)):
        log.write("StepEvent", _step(r, k))
    log.write("RoundEvent", {"round": 1, "steps": 3, "reached": True, "reward_sum": 0.5})
    log.close()
    resume = resume_point(path)
    assert resume.first_round == 2
    assert [(run, d["round"], d["step"]) for run, d in resume.held] == [("a1", 1, 0), ("a1", 1, 1), ("a1", 1, 2)]


def test_no_log_yet_means_round_0_and_nothing_held(tmp_path: Path):
    resume = resume_point(tmp_path / "none.jsonl")
    assert resume.first_round == 0 and resume.held == ()


def test_a_line_a_crash_cut_short_is_skipped_and_the_next_run_starts_a_line_of_its_own(tmp_path: Path):
    """A SIGKILL mid-write leaves half a row: reading skips it, and the next env's first row is whole."""
    path = tmp_path / "events.jsonl"
    log = EventLog(path, run="a1")
    log.write("StepEvent", _step(0, 0))
    log.close()
    with open(path, "a", encoding="utf-8") as f:
        f.write('{"t": 1.0, "run": "a1", "schema": "StepEv')
    again = EventLog(path, run="b2")
    again.write("StepEvent", _step(1, 0))
    again.close()
    rows = list(read_rows(path))
    assert [(r["run"], r["data"]["round"]) for r in rows] == [("a1", 0), ("b2", 1)]
    assert all(json.loads(line) for line in path.read_text().splitlines()[-1:])


def test_an_env_on_a_log_also_holds_each_robots_last_step_from_an_older_round(tmp_path: Path):
    """A robot cut off in round 0 may ask the restarted env for its last step (issue #31)."""
    path = tmp_path / "events.jsonl"
    log = EventLog(path, run="a1")
    log.write("StepEvent", {"round": 0, "step": 0, "actions": [0, 1, 2]})
    log.write("StepEvent", {"round": 0, "step": 1, "actions": [0, -1, 2]})
    log.write("StepEvent", {"round": 1, "step": 0, "actions": [3, -1, 4]})
    log.close()
    held = [(d["round"], d["step"]) for _, d in resume_point(path).held]
    assert held == [(0, 0), (1, 0)]
