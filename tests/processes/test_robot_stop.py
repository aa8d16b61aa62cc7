"""A SIGTERM ends a robot process cleanly at any moment (issue #16 item 3; issue #29 item 1):
exit code 143 (128 + SIGTERM, as a shell reports it) and its session closed, whether it is
starting, registering, playing or waiting to rejoin a lost
env (thesis §2.8, §6.3: a robot may leave the team, and the others play on)."""

from __future__ import annotations

import signal
import time

import numpy as np

from protocol.keys import ENV
from waiting import wait_until


def test_sigterm_at_seeded_random_moments_ends_each_robot_with_exit_code_143(local_system):
    """Each robot gets SIGTERM at its own seeded moment of the first few seconds after start
    (start-up, registration, the team's first steps), while the others play on; each exits 143."""
    moments = np.sort(np.random.default_rng(16).uniform(0.0, 4.0, size=3))
    with local_system(3, learner="sqkf", rounds=1000, seed=3, max_steps=5000, pace=100) as system:
        start = time.monotonic()
        for proc, at in zip(system.robot_procs, moments):
            time.sleep(max(0.0, start + at - time.monotonic()))  # the moment itself is the test input
            proc.send_signal(signal.SIGTERM)
        codes = system.wait_robots(30)
    assert codes == [143, 143, 143], f"exit codes {codes} after SIGTERM at {moments.round(2)} s"


def test_sigterm_during_a_rejoin_ends_the_robot_at_once_with_exit_code_143(local_system):
    """A robot whose env went away waits up to --team-timeout (here 120 s) to rejoin; a SIGTERM
    during that wait ends it within seconds, with exit code 143 (not an error after the wait)."""
    with local_system(3, learner="independent", rounds=1000, seed=1, max_steps=5000, pace=100,
                      robot_args=["--team-timeout", "120"]) as system:
        env_token = system.transport.watch(system.keys.alive(ENV))
        try:
            assert wait_until(lambda: len(system.events("StepEvent")) > 5, 60), "the team never played"
            system.env_proc.send_signal(signal.SIGKILL)
            assert env_token.wait_for(lambda alive: not alive, 20), "the env's token did not go away"
            delay = float(np.random.default_rng(17).uniform(0.2, 1.5))  # well inside the rejoin wait
            time.sleep(delay)
            sent = time.monotonic()
            for proc in system.robot_procs:
                proc.send_signal(signal.SIGTERM)
            codes = system.wait_robots(20)
            took = time.monotonic() - sent
        finally:
            env_token.close()
    assert codes == [143, 143, 143], f"exit codes {codes} after SIGTERM during the rejoin wait"
    assert took < 15, f"robots took {took:.1f} s to stop"
