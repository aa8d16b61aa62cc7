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


def test_robot_processes_plan_with_the_planner_parameters_their_learner_config_gives(local_system, tmp_path):
    """§2.5's open points as parameters (`plan_release`, `plan_margin`, `plan_radius`,
    `plan_clearance`, `plan_target`, `plan_obstacles`, `plan_eps`, `plan_window`): robot processes given them in `--learner-config` play the rounds the
    in-process path plays with the same learner configuration, which differ from the defaults'."""
    import numpy as np

    from learning.learners import make_team
    from learning.planning.arbitrator import arbitrator_for
    from learning.planning.box_planner import planner_for
    from learning.training.stepwise import run_round_stepwise
    from learning.training.variants import learner_config
    from world.config import WorldConfig
    from world.kinematic import World

    fields = {"plan_release": "away", "plan_margin": 60.0, "plan_radius": 400.0, "plan_clearance": 5.0,
              "plan_target": "path", "plan_obstacles": "remembered", "plan_eps": 5.0, "plan_window": 4}
    layout = {"box": BOX, "goal": GOAL, "obstacles": CUP}
    world_file, learner_file = tmp_path / "trap.json", tmp_path / "plan.json"
    world_file.write_text(json.dumps({"max_steps": 250, "n_obstacles": 0, "fixed_layout": layout}))
    learner_file.write_text(json.dumps(fields))

    def in_process(given: dict) -> list[int]:
        cfg = learner_config("sqkf+planner", 3, given)
        wcfg = WorldConfig(max_steps=250, n_obstacles=0, fixed_layout=layout)
        world = World(wcfg)
        world.seed_rounds(5)
        actions, _, _ = run_round_stepwise(world, make_team(cfg, seed=5), arbitrator=arbitrator_for(cfg),
                                           planner=planner_for(wcfg, cfg))
        return np.asarray(actions).tolist()

    expected = in_process(fields)
    assert expected != in_process({})
    with local_system(3, learner="sqkf+planner", rounds=1, seed=5, world_config=world_file, connect_session=False,
                      robot_args=["--learner-config", str(learner_file)]) as system:
        assert system.wait_robots(120) == [0, 0, 0]
        steps = system.events("StepEvent")
    assert [list(s["actions"]) for s in steps] == expected
