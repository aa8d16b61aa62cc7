"""The pymunk physics world (§6.4's physical system) under the distributed runtime: the env and the robots
as separate processes."""

from __future__ import annotations

import json


def test_a_round_in_the_physics_world_completes_with_robots_in_separate_processes(local_system, tmp_path):
    """The distributed runtime (§6.3) over the physics backend: env and robots as processes,
    with the physical system's policy (§6.4) — here every reward clears the threshold, so
    after the first step every robot keeps its push."""
    cfg = tmp_path / "physics.json"
    cfg.write_text(json.dumps({"backend": "physics", "max_steps": 6}))
    with local_system(3, rounds=1, world_config=cfg, connect_session=False,
                      robot_args=["--keep-actions=-100"]) as system:
        assert system.wait_robots(300) == [0, 0, 0]
        steps = system.events("StepEvent")
    assert 1 <= len(steps) <= 6 and all(len(s["actions"]) == 3 for s in steps)
    assert any(s["moved"] for s in steps)
    assert all(s["actions"] == steps[0]["actions"] for s in steps)
