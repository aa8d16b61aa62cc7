"""The first-version system (thesis §3.3, Fig 3.3) as separate processes over the runtime:
the world agent, the learning/evolution agent and three robot assistant agents; the
robots wander until one finds the box (§3.3.3), then the Fig 3.11 goal switch from
(380, 370) to (385, 60) is reached."""

from __future__ import annotations

import subprocess
import sys


def cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "robot_agent.cli", *args]


def test_the_first_version_agents_as_processes_reach_the_switched_goal():
    router = subprocess.Popen(cli("router", "--listen", "tcp/127.0.0.1:0"), stdout=subprocess.PIPE, text=True)
    procs: list[subprocess.Popen[str]] = []
    try:
        line = router.stdout.readline() if router.stdout else ""
        assert line.startswith("READY"), line
        ep = next(loc for loc in line.split()[1:] if loc.startswith("tcp/"))
        net = ["--world", "fvtest", "--connect", ep]
        world = subprocess.Popen(cli("first-version", "world", *net, "--goal-switch", "40:385,60", "--max-steps", "400",
                                     "--search"),
                                 stdout=subprocess.PIPE, text=True)
        procs.append(world)
        procs.append(subprocess.Popen(cli("first-version", "learner", *net, "--seed", "1"), stdout=subprocess.DEVNULL))
        for i in range(3):
            procs.append(subprocess.Popen(cli("first-version", "assistant", *net, "--id", str(i)),
                                          stdout=subprocess.DEVNULL))
        out, _ = world.communicate(timeout=300)
        assert world.returncode == 0, out
        assert "reached" in out and "goal (385, 60)" in out
        assert "found the box" in out and "and leads" in out  # §3.3.3: wandered to it first
    finally:
        for p in procs + [router]:
            if p.poll() is None:
                p.terminate()
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                p.kill()
        if router.stdout:
            router.stdout.close()
