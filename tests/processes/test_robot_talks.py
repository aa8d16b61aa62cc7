"""A robot that talks (issue #29 item 6): on a terminal one line kept up to date with its round,
step and steps/s; otherwise one log line per round played (thesis §6.3: a round is the unit the
team plays). The terminal is a real pseudo-terminal, the robots real processes."""

from __future__ import annotations

import os
import pty
import re
import select
import subprocess
import time



def test_on_a_terminal_a_robot_keeps_one_line_with_round_step_and_steps_per_second(local_system):
    """Robot 0's stderr on a pty: carriage-return lines naming its round of 3, its step and its
    rate, the rounds only going forward."""
    master, slave = pty.openpty()
    try:
        with local_system(3, learner="sqkf", rounds=3, seed=9, max_steps=300, logs=True, start_robots=False) as system:
            # robot 0 alone, so that no team can assemble yet; it is started again with its stderr on the
            # terminal, and then robots 1 and 2: the team plays its 3 rounds with it from the first
            # (stopped once the team played, robot 0 would rejoin at the next round and miss one)
            system.start_robot_processes(1)
            system.robot_procs[0].terminate()
            system.robot_procs[0].wait(20)
            args = system.robot_procs[0].args
            system.robot_procs[0] = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=slave, text=True)
            system.start_robot_processes()
            seen = b""
            deadline = time.monotonic() + 120
            while time.monotonic() < deadline and system.robot_procs[0].poll() is None:
                ready, _, _ = select.select([master], [], [], 0.2)
                if ready:
                    seen += os.read(master, 65536)
            while select.select([master], [], [], 0.2)[0]:
                seen += os.read(master, 65536)
            assert system.robot_procs[0].returncode == 0, seen.decode(errors="replace")[-2000:]
    finally:
        os.close(master)
        os.close(slave)
    text = seen.decode(errors="replace")
    drawn = re.findall(r"\rrobot 0: round (\d)/3, step (\d+), (\d+) steps/s", text)
    assert len(drawn) >= 2, text[-2000:]
    assert [int(r) for r, _, _ in drawn] == sorted(int(r) for r, _, _ in drawn)  # rounds only go forward
    assert any(int(steps) > 0 for _, _, steps in drawn)


def test_without_a_terminal_a_robot_logs_one_line_per_round(local_system):
    """Robot 1's stderr in a file: one INFO line per round, its steps the env's own count."""
    with local_system(3, learner="sqkf", rounds=2, seed=9, max_steps=200, logs=True, log_level="INFO") as system:
        assert system.wait_robots(120) == [0, 0, 0]
        out = system.robot_output(1).read_text()
        rounds = system.events("RoundEvent")
    said = re.findall(r"INFO robot_agent: robot 1: round (\d) of 2 played, (\d+) steps", out)
    assert [int(r) for r, _ in said] == [1, 2], out
    assert [int(n) for _, n in said] == [r["steps"] for r in rounds]  # the env's count of each round's steps
    assert "\r" not in out
