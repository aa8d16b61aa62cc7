"""One owner per process (issue #28 item 1; the thesis's envServer and robotServer each answer
their callers in turn, §3.4): mid-round, counted from /proc, the env runs at most 8 threads
and a robot at most 5, however many robots there are, because the handlers share one
executor thread and Zenoh's own threads are a fixed few."""

from __future__ import annotations

import os

import pytest

from waiting import wait_until

ENV_THREADS, ROBOT_THREADS = 8, 5


def _threads(pid: int) -> int:
    return len(os.listdir(f"/proc/{pid}/task"))


def _counts_mid_round(system) -> tuple[int, list[int]]:  # type: ignore[no-untyped-def]
    seen = len(system.events("StepEvent"))
    assert wait_until(lambda: len(system.events("StepEvent")) > seen + 20, 120)
    return _threads(system.env_proc.pid), [_threads(p.pid) for p in system.robot_procs]


@pytest.mark.parametrize("robots", [3, 20], ids=["3 robots", "20 robots"])
def test_threads_per_process_stay_few_at_any_team_size(local_system, robots):
    """A team of 3 (the thesis's) and of 20: env ≤ 8 threads, each robot ≤ 5, mid-round."""
    with local_system(robots, learner="independent", rounds=1, seed=1, max_steps=100_000, quiet=True,
                      startup_timeout=240) as system:
        env, robot = _counts_mid_round(system)
        assert env <= ENV_THREADS, f"env has {env} threads"
        assert max(robot) <= ROBOT_THREADS, f"robots have {robot} threads"
