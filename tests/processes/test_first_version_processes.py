"""The first-version system (thesis §3.3, Fig 3.3) as separate processes over the runtime:
the world agent, the learning/evolution agent and three robot assistant agents."""

from __future__ import annotations

import subprocess
import sys
from typing import Sequence

import pytest


def cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "sqkf", *args]


def run_first_version(world: str, world_args: Sequence[str], learner_args: Sequence[str] = (),
                      vision: bool = False) -> tuple[int, str]:
    """Start a router, the world, the learner and three assistants (and the vision agent);
    the world's exit code and output."""
    router = subprocess.Popen(cli("router", "--listen", "tcp/127.0.0.1:0"), stdout=subprocess.PIPE, text=True)
    procs: list[subprocess.Popen[str]] = []
    try:
        line = router.stdout.readline() if router.stdout else ""
        assert line.startswith("READY"), line
        net = ["--world", world, "--connect", next(loc for loc in line.split()[1:] if loc.startswith("tcp/"))]
        world_proc = subprocess.Popen(cli("first-version", "world", *net, *world_args), stdout=subprocess.PIPE,
                                      text=True)
        procs.append(world_proc)
        procs.append(subprocess.Popen(cli("first-version", "learner", *net, *learner_args), stdout=subprocess.DEVNULL))
        for i in range(3):
            procs.append(subprocess.Popen(cli("first-version", "assistant", *net, "--id", str(i)),
                                          stdout=subprocess.DEVNULL))
        if vision:
            procs.append(subprocess.Popen(cli("vision", "serve", *net, "--world-size", "400,400"), stdout=subprocess.DEVNULL))
        out, _ = world_proc.communicate(timeout=300)
        return world_proc.returncode, out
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


def test_the_first_version_agents_as_processes_find_the_box_and_reach_the_switched_goal():
    """§3.3.3: the robots wander until one finds the box (it leads); then the Fig 3.11 goal
    switch from (380, 370) to (385, 60) is reached."""
    code, out = run_first_version("fvtest", ["--goal-switch", "40:385,60", "--max-steps", "400", "--search"],
                                  ["--seed", "1"])
    assert code == 0, out
    assert "reached" in out and "goal (385, 60)" in out
    assert "found the box" in out and "and leads" in out


def test_a_slow_ga_does_not_hold_the_robots_up_they_keep_the_last_command():
    """§3.3.2.2: with the GA slower than the robots (many generations per decision), the
    robots go on executing the last strategy until a new one arrives."""
    _, out = run_first_version("fvslow", ["--max-steps", "60", "--hold", "0.05"], ["--generations", "400"])
    reused = int(out.split(" steps on the last command")[0].rsplit(" ", 1)[1])
    steps = int(out.split(" steps, box")[0].rsplit(" ", 1)[1])
    assert reused > 0 and steps > reused  # some steps on the last command, some on fresh ones


@pytest.mark.long
def test_with_the_vision_agent_as_the_world_state_source_the_box_pose_is_the_cameras():
    """Fig 3.3: the vision agent reports the world state; every step's box pose comes from it."""
    _, out = run_first_version("fvcam", ["--max-steps", "60", "--observed"], ["--seed", "1"], vision=True)
    steps = int(out.split(" steps, box")[0].rsplit(" ", 1)[1])
    seen = int(out.split(" box poses from the camera")[0].rsplit(" ", 1)[1])
    x, y = (float(v) for v in out.split("box at (")[1].split(")")[0].split(","))
    assert steps == 60 and seen >= 0.9 * (steps + 1)  # the start and (nearly) every step: the camera's pose
    assert ((380 - x) ** 2 + (370 - y) ** 2) ** 0.5 < 0.8 * ((380 - 60) ** 2 + (370 - 60) ** 2) ** 0.5  # on its way
