"""One owner per process (issue #28 item 1; the thesis's envServer and robotServer each answer
their callers in turn, §3.4): mid-round, counted from /proc, the env runs at most 8 threads
and a robot at most 5, however many robots there are, because the handlers share one
executor thread and Zenoh's own threads are a fixed few.

Zenoh's runtimes are tokio's, whose blocking pool starts a thread when a link opens or closes
(a robot joining, a handshake retried under load, a robot leaving) and keeps it idle for
tokio's 10 s keep-alive: the count that says what the design holds is the one once those have
gone, read while the whole team still plays."""

from __future__ import annotations

import os

import pytest

from waiting import wait_until

ENV_THREADS, ROBOT_THREADS = 8, 5
IDLE_POOL_THREADS_LEAVE = 10.0  # s, tokio's default thread keep-alive for its blocking pool


def _threads(pid: int) -> int:
    return len(os.listdir(f"/proc/{pid}/task"))


def _team_plays(system) -> bool:  # type: ignore[no-untyped-def]
    return system.env_proc.poll() is None and all(p.poll() is None for p in system.robot_procs)


@pytest.mark.parametrize("robots", [3, 20], ids=["3 robots", "20 robots"])
def test_threads_per_process_stay_few_at_any_team_size(local_system, robots):
    """A team of 3 (the thesis's) and of 20: env ≤ 8 threads, each robot ≤ 5, mid-round."""
    with local_system(robots, learner="independent", rounds=1_000, seed=1, max_steps=100_000, quiet=True,
                      startup_timeout=240) as system:
        seen = len(system.events("StepEvent"))
        assert wait_until(lambda: len(system.events("StepEvent")) > seen + 20, 120), "the team never stepped"
        counts: dict[str, object] = {}

        def few() -> bool:
            try:
                counts["env"] = _threads(system.env_proc.pid)
                counts["robots"] = robot = [_threads(p.pid) for p in system.robot_procs]
            except FileNotFoundError:  # a process ended: the check below says so
                return True
            return counts["env"] <= ENV_THREADS and max(robot) <= ROBOT_THREADS  # type: ignore[operator]

        bounded = wait_until(few, 3 * IDLE_POOL_THREADS_LEAVE, poll=0.5)
        assert _team_plays(system), "a process ended before the count: it was not read mid-round"
        assert bounded, f"env has {counts['env']} threads, robots have {counts['robots']}"
