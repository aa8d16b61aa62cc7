"""The loop closed through vision (issue #6 item 5, docs/architecture.md §7 observed mode): the env
shows the synthetic camera its simulated truth, `sqkf vision` answers with pose
estimates, and the env takes the box pose from them; a full round runs this way, with
every process separate."""

from __future__ import annotations

import json

from protocol.codec import decode
from protocol.models import StepEvent, VisionPoses
from transport.mcap_log import read_log


def test_a_full_round_in_observed_mode_takes_every_box_pose_from_the_camera(local_system, tmp_path):
    cfg = tmp_path / "world.json"
    cfg.write_text(json.dumps({"max_steps": 15}))
    rec = tmp_path / "loop.mcap"
    with local_system(3, rounds=1, world_config=cfg, connect_session=False, env_args=["--observed"],
                      observers=[["record", str(rec)], ["vision", "serve"]]) as system:
        assert system.wait_robots(180) == [0, 0, 0]
        assert system.stop_observers() == [130, 130]  # 128 + SIGINT
        steps = system.events("StepEvent")
    assert len(steps) == 15 or steps[-1]["reached"]
    logged = list(read_log(rec))
    seen = {(v.round, v.step): v for v in (decode(m.payload, VisionPoses) for m in logged if m.schema == "VisionPoses")}
    published = [decode(m.payload, StepEvent) for m in logged if m.schema == "StepEvent"]
    assert len(published) == len(steps)
    used = 0
    for e in published:
        box = next((p for p in seen[(e.round, e.step)].poses if p.name == "box"), None)  # every step was shown
        if box is not None:  # robots standing on the box can hide a blob; then the env keeps its own pose
            assert (e.box.x, e.box.y, e.box.theta) == (box.x, box.y, box.theta)  # the camera's, not the env's
            used += 1
    assert used >= 0.9 * len(published)
