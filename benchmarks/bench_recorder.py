"""What recording costs per message (issue #19): `Recorder.write` on a realistic mix of a
world's traffic (step events, world snapshots, robot states, traces), microseconds of one
core per message, and the file's size. Run it on two checkouts to compare formats:

    python benchmarks/bench_recorder.py [--messages 20000]
    PYTHONPATH=/path/to/old/checkout python /path/to/old/checkout/benchmarks/bench_recorder.py

With this checkout's code it also times `WorldRecorder` (wire messages plus the Foxglove scene).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import machine  # noqa: E402

from protocol.codec import encode  # noqa: E402
from protocol.models import Obstacle, Point, Pose, RobotState, StepEvent, TraceBatch, WorldEvent  # noqa: E402


def traffic(n: int) -> list[tuple[str, bytes]]:
    """A world's mix: per step one event, three robot states every fourth step, a trace every
    tenth, a world snapshot every fiftieth."""
    world = WorldEvent(round=0, step=0, world_version=1, width=950, height=700, box_length=120, box_width=80,
                       detection_radius=200, box=Pose(x=400, y=300), goal=Point(x=800, y=600), goal_tolerance=40,
                       obstacles=tuple(Obstacle(x=100 + 70 * i, y=150 + 30 * i, radius=25) for i in range(11)))
    out: list[tuple[str, bytes]] = []
    step = 0
    while len(out) < n:
        out.append(("sqkf/b/env/events", encode(StepEvent(
            round=0, step=step, actions=(1, 2, 3), reward=0.5, r_distance=0.4, r_rotation=0.1, r_obstacle=0.0,
            box=Pose(x=400 + step * 0.1, y=300, theta=0.01 * step), goal=Point(x=800, y=600), moved=True,
            reached=False, done=False, world_version=1, members=(0, 1, 2)))))
        if step % 4 == 0:
            out += [(f"sqkf/b/robot/{i}/state", encode(RobotState(robot_id=i, alive=True, sleeping=False,
                                                                  pose=Pose(x=380, y=300 + i), last_action=i,
                                                                  round=0, step=step))) for i in range(3)]
        if step % 10 == 0:
            out.append(("sqkf/b/trace/env", encode(TraceBatch(service="env", methods=("report_step",),
                                                              calls=(0,) * 30, ok=(True,) * 30,
                                                              latency_us=(20.0,) * 30, at=(1.0,) * 30))))
        if step % 50 == 0:
            out.append(("sqkf/b/env/events", encode(world.model_copy(update={"step": step}))))
        step += 1
    return out[:n]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--messages", type=int, default=20000)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    print(f"machine: {machine()}")
    messages = traffic(args.messages)
    makers = {"Recorder": lambda p: __import__("transport.mcap_log", fromlist=["Recorder"]).Recorder(p)}
    try:
        from observer.world_recorder import WorldRecorder

        makers["WorldRecorder (wire + scene)"] = lambda p: WorldRecorder(p, "b")
    except ImportError:
        pass
    for name, make in makers.items():
        per, size = [], 0
        for _ in range(args.repeats):
            with tempfile.TemporaryDirectory() as tmp:
                path = Path(tmp) / "r.mcap"
                rec = make(path)
                t0 = time.process_time()
                for i, (k, p) in enumerate(messages):
                    rec.write(k, p, i * 1_000_000)
                rec.close()
                per.append((time.process_time() - t0) / len(messages) * 1e6)
                size = path.stat().st_size
        print(f"{name:<30} median {statistics.median(per):6.1f} µs of CPU a message  runs "
              f"{', '.join(f'{x:.1f}' for x in per)}; file {size / 1024:.0f} KiB for {len(messages)} messages")


if __name__ == "__main__":
    main()
