"""A world's traffic as Foxglove's 3-D scene (``foxglove.SceneUpdate``): the arena, goal,
obstacles (removable ones lighter), the box, its trail this round and the robots, so the
3D panel of Foxglove or Lichtblick draws a recording or a live world with no plugin.

A world unit is drawn as 1 cm (the thesis's 950 × 700 world is 9.5 m × 7 m), in frame
``world``: x right, y up, as docs/architecture.md §3 has it. Each update replaces the whole scene (one
delete-all, then every entity), so a player that seeks anywhere shows a whole world. A
world steps hundreds of times a second, so scenes come at most ``rate`` times a second of
the traffic's own time (and at every round's end and every new layout), and the trail
keeps at most ``max_trail`` points, thinned evenly, so a scene stays a few kilobytes.
"""

from __future__ import annotations

import math

from foxglove.messages import (Color, CubePrimitive, CylinderPrimitive, LinePrimitive, LinePrimitiveLineType,
                               Point3, Pose, Quaternion, SceneEntity, SceneEntityDeletion, SceneEntityDeletionType,
                               SceneUpdate, TextPrimitive, Timestamp, Vector3)

from protocol.models import Message, RobotState, StepEvent, WorldEvent

__all__ = ["SceneFeed", "FRAME", "METRES_PER_UNIT", "scene_schema"]

FRAME = "world"
METRES_PER_UNIT = 0.01
_BOX_HEIGHT, _OBSTACLE_HEIGHT, _ROBOT_RADIUS, _ROBOT_HEIGHT = 0.25, 0.3, 0.2, 0.3  # metres
_FIXED, _REMOVABLE = Color(r=0.35, g=0.35, b=0.38, a=1.0), Color(r=0.6, g=0.75, b=0.9, a=0.8)
_BOX, _TRAIL = Color(r=0.94, g=0.55, b=0.16, a=1.0), Color(r=0.12, g=0.35, b=0.8, a=1.0)
_GOAL, _ROBOT, _INK = Color(r=0.24, g=0.67, b=0.24, a=0.45), Color(r=0.63, g=0.12, b=0.12, a=1.0), \
    Color(r=0.1, g=0.1, b=0.1, a=1.0)


def scene_schema():
    """The ``foxglove.SceneUpdate`` schema (protobuf), as the Foxglove SDK ships it."""
    return SceneUpdate.get_schema()


def _pose(x: float, y: float, z: float = 0.0, theta: float = 0.0) -> Pose:
    return Pose(position=Vector3(x=x * METRES_PER_UNIT, y=y * METRES_PER_UNIT, z=z),
                orientation=Quaternion(x=0.0, y=0.0, z=math.sin(theta / 2), w=math.cos(theta / 2)))


def _label(x: float, y: float, z: float, text: str) -> TextPrimitive:
    return TextPrimitive(pose=_pose(x, y, z), billboard=True, font_size=14.0, scale_invariant=True, color=_INK,
                         text=text)


class SceneFeed:
    """Folds wire messages into the scene; `update` returns a new scene when the box or the
    world changed (a step or a world snapshot), else None."""

    def __init__(self, rate: float = 10.0, max_trail: int = 400) -> None:
        self.world: WorldEvent | None = None
        self.box: tuple[float, float, float] | None = None
        self.trail: list[tuple[float, float]] = []
        self.round = -1
        self.robots: dict[int, RobotState] = {}
        self.interval_ns, self.max_trail = int(1e9 / rate), max_trail
        self._last_ns: int | None = None

    def update(self, message: Message, t_ns: int = 0) -> SceneUpdate | None:
        """Fold in ``message`` seen at ``t_ns``; the scene if one is due."""
        urgent = False
        if isinstance(message, RobotState):
            self.robots[message.robot_id] = message
            return None
        if isinstance(message, WorldEvent):
            urgent = self.world is None or message.world_version != self.world.world_version
            self.world = message
            if message.round != self.round:
                self._new_round(message.round, (message.box.x, message.box.y, message.box.theta))
                urgent = True
        elif isinstance(message, StepEvent):
            if message.round != self.round:
                self._new_round(message.round, None)
            self.box = (message.box.x, message.box.y, message.box.theta)
            self._extend(self.box[:2])
            urgent = message.done
        else:
            return None
        if self.world is None or self.box is None:
            return None
        if not urgent and self._last_ns is not None and t_ns - self._last_ns < self.interval_ns:
            return None
        self._last_ns = t_ns
        return self.scene()

    def _extend(self, point: tuple[float, float]) -> None:
        if self.trail and math.dist(self.trail[-1], point) < 1.0:
            return  # the box barely moved: no new corner in its path
        self.trail.append(point)
        if len(self.trail) > self.max_trail:
            self.trail = self.trail[::2] + ([self.trail[-1]] if len(self.trail) % 2 == 0 else [])

    def _new_round(self, round_index: int, start: tuple[float, float, float] | None) -> None:
        self.round, self.box = round_index, start
        self.trail = [start[:2]] if start is not None else []

    def scene(self, time_ns: int | None = None) -> SceneUpdate:
        """The whole scene as it stands."""
        assert self.world is not None and self.box is not None
        w, stamp = self.world, None if time_ns is None else Timestamp(time_ns // 10**9, time_ns % 10**9)

        def entity(eid: str, **parts) -> SceneEntity:
            return SceneEntity(timestamp=stamp, frame_id=FRAME, id=eid, **parts)

        corners = [(0, 0), (w.width, 0), (w.width, w.height), (0, w.height)]
        entities = [entity("arena", lines=[LinePrimitive(
            type=LinePrimitiveLineType.LineLoop, thickness=2.0, scale_invariant=True, color=_INK,
            points=[Point3(x=x * METRES_PER_UNIT, y=y * METRES_PER_UNIT, z=0.0) for x, y in corners])])]
        d = 2 * w.goal_tolerance * METRES_PER_UNIT
        entities.append(entity("goal", cylinders=[CylinderPrimitive(
            pose=_pose(w.goal.x, w.goal.y, 0.005), size=Vector3(x=d, y=d, z=0.01), bottom_scale=1.0, top_scale=1.0,
            color=_GOAL)], texts=[_label(w.goal.x, w.goal.y, 0.05, "goal")]))
        for i, o in enumerate(w.obstacles):
            d = 2 * o.radius * METRES_PER_UNIT
            entities.append(entity(f"obstacle/{i}", cylinders=[CylinderPrimitive(
                pose=_pose(o.x, o.y, _OBSTACLE_HEIGHT / 2), size=Vector3(x=d, y=d, z=_OBSTACLE_HEIGHT),
                bottom_scale=1.0, top_scale=1.0, color=_REMOVABLE if o.removable else _FIXED)]))
        bx, by, bt = self.box
        entities.append(entity("box", cubes=[CubePrimitive(
            pose=_pose(bx, by, _BOX_HEIGHT / 2, bt),
            size=Vector3(x=w.box_length * METRES_PER_UNIT, y=w.box_width * METRES_PER_UNIT, z=_BOX_HEIGHT),
            color=_BOX)], texts=[_label(bx, by, _BOX_HEIGHT + 0.1, f"round {self.round}")]))
        path = self.trail + ([(bx, by)] if self.trail and self.trail[-1] != (bx, by) else [])
        if len(path) > 1:  # drawn above the box's top, so it stays visible under it; it ends at the box
            entities.append(entity("trail", lines=[LinePrimitive(
                type=LinePrimitiveLineType.LineStrip, thickness=3.0, scale_invariant=True, color=_TRAIL,
                points=[Point3(x=x * METRES_PER_UNIT, y=y * METRES_PER_UNIT, z=_BOX_HEIGHT + 0.01)
                        for x, y in path])]))
        for rid, r in sorted(self.robots.items()):
            if r.round not in (-1, self.round) or not r.alive:
                continue
            d = 2 * _ROBOT_RADIUS
            entities.append(entity(f"robot/{rid}", cylinders=[CylinderPrimitive(
                pose=_pose(r.pose.x, r.pose.y, _ROBOT_HEIGHT / 2, r.pose.theta),
                size=Vector3(x=d, y=d, z=_ROBOT_HEIGHT), bottom_scale=1.0, top_scale=1.0, color=_ROBOT)],
                texts=[_label(r.pose.x, r.pose.y, _ROBOT_HEIGHT + 0.1, f"robot {rid}")]))
        return SceneUpdate(deletions=[SceneEntityDeletion(timestamp=stamp, type=SceneEntityDeletionType.All)],
                           entities=entities)
