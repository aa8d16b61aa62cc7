"""§2.5's arbitrator in the distributed runtime: `sqkf robot --arbitrate` in separate processes, on
Fig 2.3's trap: a cup of obstacles between the box and the goal."""

from __future__ import annotations

import json

from world.scenario import TRAP_BOX as BOX, TRAP_CUP as CUP, TRAP_GOAL as GOAL


def test_robot_processes_run_the_trap_with_arbitration_on(local_system, tmp_path):
    """`sqkf robot --arbitrate` in separate processes, on a constructed layout (`fixed_layout`)."""
    cfg = tmp_path / "trap.json"
    cfg.write_text(json.dumps({"max_steps": 40, "n_obstacles": 0,
                               "fixed_layout": {"box": BOX, "goal": GOAL, "obstacles": CUP}}))
    with local_system(3, rounds=1, world_config=cfg, connect_session=False, robot_args=["--arbitrate"]) as system:
        assert system.wait_robots(120) == [0, 0, 0]
        steps = system.events("StepEvent")
    assert len(steps) == 40 or steps[-1]["reached"]
    assert all(len(set(s["actions"])) == 3 for s in steps)
