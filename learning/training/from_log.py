"""A robot's learning replayed from the env's event log (issue #31: nothing learned is lost, and
no step is learned twice). Every step the log records the robot pushing in is learned as the
robot learned it: the state before (the box after the step before, or the round's first box),
the env's record of the joint action (`learned_joint`), the reward and the state after. So a
robot's tables after any number of dropped links equal the replay of the log through a fresh
learner, and tables lost with a robot's disk can be rebuilt from the env's."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Collection, Iterable

from learning.learners.base import Learner
from learning.learners.joint import learned_joint
from protocol.models import ABSENT
from robot_model.perception import state_of

__all__ = ["Replayed", "replay_robot"]

Row = dict[str, Any]


@dataclass
class Replayed:
    steps: int = 0  # steps learned
    rounds: int = 0  # rounds learned in, each counted once: (env run, round)


class _World:
    """The world as the log shows it: the layout of each (run, world version), and the box."""

    def __init__(self) -> None:
        self.layouts: dict[tuple[str, int], tuple[tuple[float, float], tuple[tuple[float, float, float], ...]]] = {}
        self.radius = 0.0
        self.box: dict[tuple[str, int], tuple[tuple[float, float, float], int]] = {}  # (run, round) → box, version

    def saw(self, run: str, world: dict[str, Any]) -> None:
        goal = (world["goal"]["x"], world["goal"]["y"])
        obstacles = tuple((o["x"], o["y"], o["radius"]) for o in world["obstacles"])
        self.layouts[(run, world["world_version"])] = (goal, obstacles)
        self.radius = world["detection_radius"]
        key = (run, world["round"])
        if key not in self.box:  # the round's first box: the world as it was published at the round's start
            self.box[key] = (_pose(world["box"]), world["world_version"])

    def state(self, run: str, box: tuple[float, float, float], version: int) -> int:
        goal, obstacles = self.layouts[(run, version)]
        return state_of(box, goal, obstacles, self.radius)


def _pose(p: dict[str, float]) -> tuple[float, float, float]:
    return (p["x"], p["y"], p.get("theta", 0.0))


def replay_robot(rows: Iterable[Row], learner: Learner, robot_id: int,
                 unheard: Collection[tuple[str, int, int]] = ()) -> Replayed:
    """Teach ``learner`` (fresh, or loaded from the tables the robot started with) every step of
    the env log's ``rows`` (``{"run", "schema", "data"}``, in order) that robot ``robot_id``
    pushed in, but those it never heard back about (``unheard``: (env run, round, step), as its
    saved tables' metadata lists them: it gave up on the env while waiting for them)."""
    skipped = {tuple(u) for u in unheard}
    world, done = _World(), Replayed()
    started: set[tuple[str, int]] = set()
    for row in rows:
        schema, data, run = row["schema"], row["data"], str(row.get("run", ""))
        if schema == "WorldEvent":
            world.saw(run, data)
            continue
        if schema != "StepEvent":
            continue
        key = (run, data["round"])
        before, version = world.box[key]
        after = _pose(data["box"])
        world.box[key] = (after, data["world_version"])
        actions = tuple(data["actions"])
        if actions[robot_id] == ABSENT or (run, data["round"], data["step"]) in skipped:
            continue
        if key not in started:
            learner.start_round()
            started.add(key)
        s = world.state(run, before, version)
        s2 = world.state(run, after, data["world_version"])
        learner.learn(s, learned_joint(actions, learner.sequential), data["reward"], s2, data["reached"])
        done.steps += 1
    done.rounds = len(started)
    return done
