"""A top-down picture of a round (box, robots, obstacles, goal, trajectory), drawn with OpenCV
from the env's own messages: the world snapshots (`WorldEvent`) and the step events
(`StepEvent`). The renderer of recordings and the PettingZoo environment's ``render`` both
draw with it.

A step's picture shows the box where it ends the step and the robots where they pushed
(the contact points of their actions on the box before the step, Fig 3.16). Around the
world: axes in world units (docs/architecture.md §3: 950 × 700, x right, y up), and a panel
with the legend and the round's outcome (reached or not, steps, the round's total and
average reward, eq 3.15)."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from protocol.actions import ACTIONS, box_to_world, contact_point_world, push_direction_world
from protocol.models import StepEvent, WorldEvent

__all__ = ["RoundRecord", "draw_frame", "outcome", "Layout", "layout", "COLOURS"]

_BG, _INK = (255, 255, 255), (40, 40, 40)
_OBSTACLE, _REMOVABLE = (120, 120, 120), (190, 190, 190)
_GOAL, _BOX, _PATH, _ROBOT = (60, 170, 60), (40, 140, 240), (200, 90, 30), (30, 30, 160)  # BGR
COLOURS = {"fixed obstacle": _OBSTACLE, "removable obstacle": _REMOVABLE, "robot (where it pushed)": _ROBOT,
           "goal": _GOAL, "box": _BOX, "box at the start": _INK, "box's trail": _PATH}  # the legend, in its order
_OUTCOME_LINES = 4  # the outcome's lines, at most: the legend below them stays put from frame to frame
_LEFT, _TOP, _BOTTOM, _PANEL = 56, 28, 44, 230  # margins around the world, in pixels
_FONT = cv2.FONT_HERSHEY_SIMPLEX


@dataclass(frozen=True)
class RoundRecord:
    round: int
    world: WorldEvent  # the snapshot at the round's start
    worlds: tuple[WorldEvent, ...]  # every snapshot of the round, for obstacles that come and go
    steps: tuple[StepEvent, ...]


class _Canvas:
    def __init__(self, world: WorldEvent, max_side: int) -> None:
        self.scale = max_side / max(world.width, world.height)
        self.w, self.h = int(round(world.width * self.scale)), int(round(world.height * self.scale))

    def px(self, x: float, y: float) -> tuple[int, int]:
        return int(round(x * self.scale)), int(round(self.h - y * self.scale))  # y up


def _world_at(rec: RoundRecord, step: int) -> WorldEvent:
    current = rec.world
    for w in rec.worlds:
        if w.step <= step:
            current = w
    return current


def _draw_world(rec: RoundRecord, upto: int, cv: _Canvas) -> np.ndarray:
    """The world after the first ``upto`` steps, at the canvas's scale."""
    world = _world_at(rec, upto)
    img = np.full((cv.h, cv.w, 3), _BG, dtype=np.uint8)
    cv2.rectangle(img, (0, 0), (cv.w - 1, cv.h - 1), _INK, 1)
    for o in world.obstacles:
        cv2.circle(img, cv.px(o.x, o.y), max(1, int(o.radius * cv.scale)), _REMOVABLE if o.removable else _OBSTACLE,
                   -1, cv2.LINE_AA)
    poses = [(rec.world.box.x, rec.world.box.y, rec.world.box.theta)]
    poses += [(s.box.x, s.box.y, s.box.theta) for s in rec.steps[:upto]]
    hl, hw = world.box_length / 2, world.box_width / 2

    def outline(pose: tuple[float, float, float]) -> np.ndarray:
        return np.array([cv.px(*box_to_world(pose, c)) for c in ((-hl, -hw), (hl, -hw), (hl, hw), (-hl, hw))],
                        dtype=np.int32)

    cv2.polylines(img, [outline(poses[0])], True, _INK, 1, cv2.LINE_AA)  # where the round started
    box = poses[-1]
    corners = outline(box)
    cv2.fillPoly(img, [corners], _BOX, cv2.LINE_AA)
    cv2.polylines(img, [corners], True, _INK, 1, cv2.LINE_AA)
    cv2.arrowedLine(img, cv.px(box[0], box[1]), cv.px(*box_to_world(box, (hl, 0.0))), _INK, 1, cv2.LINE_AA)
    if len(poses) > 1:  # the centre's path, over the box so it stays visible
        pts = np.array([cv.px(p[0], p[1]) for p in poses], dtype=np.int32)
        cv2.polylines(img, [pts], False, _PATH, 2, cv2.LINE_AA)
    gx, gy = world.goal.x, world.goal.y  # over the box: a box that reached the goal does not hide it
    cv2.circle(img, cv.px(gx, gy), max(2, int(world.goal_tolerance * cv.scale)), _GOAL, 2, cv2.LINE_AA)
    cv2.drawMarker(img, cv.px(gx, gy), _GOAL, cv2.MARKER_CROSS, 12, 2)
    if upto > 0:
        step = rec.steps[upto - 1]
        before = poses[-2]
        for rid, k in enumerate(step.actions):
            if not 0 <= k < len(ACTIONS):
                continue
            cx, cy = contact_point_world(before, k)
            dx, dy = push_direction_world(before, k)
            tail = cv.px(cx - 25 * dx, cy - 25 * dy)
            cv2.arrowedLine(img, tail, cv.px(cx, cy), _ROBOT, 2, cv2.LINE_AA, tipLength=0.35)
            cv2.circle(img, tail, 6, _ROBOT, -1, cv2.LINE_AA)
            cv2.putText(img, str(rid), (tail[0] + 7, tail[1] - 7), cv2.FONT_HERSHEY_SIMPLEX, 0.4, _ROBOT, 1,
                        cv2.LINE_AA)
    return img


@dataclass(frozen=True)
class Layout:
    """Where the world sits in a frame: its top-left pixel, its scale, and the frame's size."""

    left: int
    top: int
    scale: float
    width: int
    height: int


def layout(world: WorldEvent, max_side: int = 720) -> Layout:
    cv = _Canvas(world, max_side)
    return Layout(_LEFT, _TOP, cv.scale, _LEFT + cv.w + _PANEL, _TOP + cv.h + _BOTTOM)


def outcome(rec: RoundRecord, upto: int | None = None) -> list[str]:
    """The round's outcome after ``upto`` steps (default: all): whether the box reached the
    goal, the steps, and the reward summed over the round and per step (not the last step's)."""
    steps = rec.steps if upto is None else rec.steps[:upto]
    if not steps:
        return [f"round {rec.round}", "start"]
    total = sum(s.reward for s in steps)
    last = steps[-1]
    if last.reached:
        state = f"goal reached in {len(steps)} steps"
    elif upto is not None and upto < len(rec.steps):
        state = f"step {len(steps)} of {len(rec.steps)}"
    else:
        state = f"not reached: {len(steps)} steps"
    return [f"round {rec.round}", state, f"total reward {total:+.2f}", f"average {total / len(steps):+.3f} / step"]


def _axes(img: np.ndarray, lay: Layout, world: WorldEvent) -> None:
    x0, y1 = lay.left, lay.top + int(round(world.height * lay.scale))
    step = 100.0 if max(world.width, world.height) > 300 else 10.0
    v = 0.0
    while v <= world.width + 1e-9:
        px = x0 + int(round(v * lay.scale))
        cv2.line(img, (px, y1), (px, y1 + 5), _INK, 1)
        cv2.putText(img, f"{v:g}", (px - 10, y1 + 18), _FONT, 0.38, _INK, 1, cv2.LINE_AA)
        v += step
    v = 0.0
    while v <= world.height + 1e-9:
        py = y1 - int(round(v * lay.scale))
        cv2.line(img, (x0 - 5, py), (x0, py), _INK, 1)
        cv2.putText(img, f"{v:g}", (x0 - 40, py + 4), _FONT, 0.38, _INK, 1, cv2.LINE_AA)
        v += step
    cv2.putText(img, "x (world units)", (x0 + 4, y1 + 36), _FONT, 0.42, _INK, 1, cv2.LINE_AA)
    cv2.putText(img, "y (world units)", (4, lay.top - 10), _FONT, 0.42, _INK, 1, cv2.LINE_AA)


def _panel(img: np.ndarray, lay: Layout, lines: list[str]) -> None:
    x = lay.width - _PANEL + 14
    y = lay.top + 8
    for i, text in enumerate(lines):
        cv2.putText(img, text, (x, y + 10 + 22 * i), _FONT, 0.5 if i == 0 else 0.45, _INK, 1, cv2.LINE_AA)
    y += 22 * max(_OUTCOME_LINES, len(lines)) + 14
    cv2.putText(img, "legend", (x, y + 10), _FONT, 0.45, _INK, 1, cv2.LINE_AA)
    y += 22
    for name, colour in COLOURS.items():
        centre = (x + 8, y + 5)
        if name.startswith("robot"):
            cv2.circle(img, centre, 6, colour, -1, cv2.LINE_AA)
        elif name == "goal":
            cv2.circle(img, centre, 7, colour, 2, cv2.LINE_AA)
        elif name == "box's trail":
            cv2.line(img, (x, y + 5), (x + 16, y + 5), colour, 3, cv2.LINE_AA)
        elif name == "box at the start":
            cv2.rectangle(img, (x, y - 3), (x + 16, y + 13), colour, 1)
        else:
            cv2.rectangle(img, (x, y - 3), (x + 16, y + 13), colour, -1)
        cv2.putText(img, name, (x + 26, y + 10), _FONT, 0.42, _INK, 1, cv2.LINE_AA)
        y += 22


def draw_frame(rec: RoundRecord, upto: int, max_side: int = 720) -> np.ndarray:
    """The picture after the first ``upto`` steps (0: the start), as a BGR image: the world,
    its axes, the legend and the outcome so far."""
    world = _world_at(rec, upto)
    cv, lay = _Canvas(world, max_side), layout(world, max_side)
    img = np.full((lay.height, lay.width, 3), _BG, dtype=np.uint8)
    img[lay.top:lay.top + cv.h, lay.left:lay.left + cv.w] = _draw_world(rec, upto, cv)
    _axes(img, lay, world)
    _panel(img, lay, outcome(rec, None if upto >= len(rec.steps) else upto))
    return img
