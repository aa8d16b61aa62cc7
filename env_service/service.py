"""The environment / synchronisation service: the thesis's ``envServer`` (Appendix,
envServerInterface) over a `World`.

It keeps the robot registry, the readiness barrier and the global reward; when the last
robot declares itself ready it applies the box response, clears readiness and publishes
the step (and the round's end). That one publication is the step's ``awakeAllRobots``
(docs/architecture.md §5): every robot agent subscribes to the events. It never sees a Q-table.
Wake-ups and events go out through ``notify``, which the process wiring runs off the
request thread so no request handler ever calls another service.

It keeps two kinds of state. The barrier's bookkeeping (registry, actions, readiness, team)
changes on the request threads under a short lock. The World is touched only by the world
thread (``run_world`` / ``call_world``: an `EnvLoop` in a process, inline for a service that
one thread drives): the box response, a new round's layout, a camera's box pose. A request
never waits for a box response; the reads answer from the scene the world thread left.
"""

from __future__ import annotations

import functools
import logging
import threading
from dataclasses import dataclass
from typing import Callable, TypeVar

from world.dynamics import pose_is_free
from env_service.view import EnvView
from world.kinematic import StepResult, World
from protocol.models import (ABSENT, EMPTY, Empty, ErrorKind, Message, Obstacle, Point, Pose, RobotData, RobotId,
                             RobotIdReply, RobotStatus, RoundEvent, SetBoxPose, SetRobotAction, SetRobotPose, SetRobotStatus,
                             StepEvent, StepReport, WorldEvent)
from transport.rpc import ServiceError

__all__ = ["EnvService", "Notice", "Publish", "Wake"]

log = logging.getLogger(__name__)

T = TypeVar("T")


@dataclass(frozen=True)
class Wake:
    """Call ``awake_me`` on these robots."""

    robots: tuple[int, ...]


@dataclass(frozen=True)
class Publish:
    """Publish this event on the env's events key."""

    event: Message


Notice = Wake | Publish  # what the service asks its wiring to do after a change


def _locked(method: Callable[..., T]) -> Callable[..., T]:
    """The bookkeeping changes under the service's lock (held briefly: never across a step)."""
    @functools.wraps(method)
    def run(self: "EnvService", *args: object) -> T:
        with self._lock:
            return method(self, *args)
    return run


@dataclass(frozen=True)
class _Scene:
    """What the reads need of the World, copied by the world thread after each change."""

    round_index: int
    steps: int
    box: Pose
    goal: Point
    obstacles: tuple[Obstacle, ...]


class EnvService:
    def __init__(self, world: World, seed: int, notify: Callable[[Notice], None] | None = None, *,
                 run_world: Callable[[Callable[[], None]], None] | None = None,
                 call_world: Callable[[Callable[[], T]], T] | None = None) -> None:
        self.world = world
        self.config = world.config
        self.n_robots = world.config.n_robots
        self.notify = notify or (lambda _n: None)
        self._run_world = run_world or (lambda work: work())  # hand work to the world thread, don't wait
        self._call_world = call_world or (lambda work: work())  # … and wait for its result
        self._lock = threading.RLock()
        self._layout: tuple[bytes, Point, tuple[Obstacle, ...]] | None = None  # the scene's goal and obstacles
        self.stepping = False  # a box response (or the next round's layout) is under way on the world thread
        self.robots: dict[int, RobotData] = {}
        self.status: dict[int, bool] = {}
        self.poses: dict[int, Pose] = {}
        self.actions: dict[int, int] = {}
        self.ready: set[int] = set()
        self.global_reward = 0.0
        self.round_reward = 0.0
        self.last_step: StepResult | None = None
        self.round_done = False
        self.last_actions: tuple[int, ...] = ()
        self.world_version = 0  # bumped when the goal or the obstacles change, so robots may cache them
        # the team of the current step: once all n robots have registered, every alive robot;
        # a robot that dies leaves it at once, one that re-registers joins at the next step
        self.members: set[int] = set()
        self.assembled = False
        self.departed: set[int] = set()  # died or left; add_robot again to rejoin
        self.world.reset(seed)
        self.step_index = 0
        self._scene = self._take_scene()
        self.round_index = self._scene.round_index

    # -- registry ------------------------------------------------------------------
    def _known(self, robot_id: int) -> None:
        if robot_id not in self.robots:
            raise ServiceError(ErrorKind.UNKNOWN_ROBOT,
                               f"robot {robot_id} is not registered (known: {sorted(self.robots)})")

    @_locked
    def add_robot(self, req: RobotData) -> RobotIdReply:
        """Register a robot; a robot that died or left may register again (it rejoins at the next step).
        The same registration again is a retry and changes nothing, so the call is idempotent."""
        if req.robot_id in self.robots and req.robot_id not in self.departed:
            if req == self.robots[req.robot_id]:
                return RobotIdReply(robot_id=req.robot_id)
            raise ServiceError(ErrorKind.DUPLICATE, f"robot {req.robot_id} is already registered (as "
                               f"{self.robots[req.robot_id].url!r})")
        if not 0 <= req.robot_id < self.n_robots:
            raise ServiceError(ErrorKind.BAD_REQUEST, f"robot_id {req.robot_id} outside 0..{self.n_robots - 1} for a "
                               f"{self.n_robots}-robot world")
        rejoined = req.robot_id in self.departed
        self.departed.discard(req.robot_id)
        self.robots[req.robot_id] = req
        log.info("robot %d %s (%d of %d registered)", req.robot_id, "rejoined" if rejoined else "registered",
                 len(self.robots), self.n_robots)
        self.status[req.robot_id] = req.status
        self.poses[req.robot_id] = req.pose
        if not self.assembled and len(self.robots) == self.n_robots:
            self.assembled = True
            self.members = self._team()
            log.info("the team of %d is assembled: round %d starts", self.n_robots, self.round_index)
        elif self.assembled and not self.members:  # the whole team had gone: start again with this one
            self.members = self._team()
        return RobotIdReply(robot_id=req.robot_id)

    def _team(self) -> set[int]:
        return {i for i in self.robots if self.status[i] and i not in self.departed}

    @_locked
    def set_robot_pose(self, req: SetRobotPose) -> Empty:
        self._known(req.robot_id)
        self.poses[req.robot_id] = req.pose
        return EMPTY

    @_locked
    def mark_presence(self, robot_id: int, alive: bool) -> bool:
        """Liveliness says robot ``robot_id`` came or went; True if a registered robot's status changed.

        A robot that went leaves the team at once: its slot of this step becomes absent, and
        if every remaining member is already ready the step is applied now (the sequence
        re-forms from the robots that remain, §2.8)."""
        if robot_id not in self.robots or self.status[robot_id] == alive:
            return False
        self.status[robot_id] = alive
        if not alive:
            self._depart(robot_id)
        return True

    def _depart(self, robot_id: int) -> None:
        self.departed.add(robot_id)
        self.members.discard(robot_id)
        self.ready.discard(robot_id)
        self.actions.pop(robot_id, None)
        self._maybe_advance()

    def _maybe_advance(self) -> None:
        """Once every member is ready, hand the step (or the next round) to the world thread."""
        if self.stepping or not self.members or not self.members <= self.ready:
            return
        self.stepping = True
        self._run_world(self._next_round if self.round_done else self._apply_step)

    def _member(self, robot_id: int) -> None:
        if robot_id in self.departed:
            raise ServiceError(ErrorKind.NOT_MEMBER, f"robot {robot_id} left the team (it died or lost its link); "
                               "add_robot to rejoin")
        if robot_id not in self.members:
            raise ServiceError(ErrorKind.WRONG_PHASE, f"robot {robot_id} joins the team at the next step, not step "
                               f"{self.step_index}")

    @_locked
    def set_robot_status(self, req: SetRobotStatus) -> Empty:
        """A robot's status (§2.8's robot status list). A robot that sets its own to False is
        leaving: it leaves the team at once, as if its liveliness token had gone, so nobody
        waits for it; ``add_robot`` brings it back."""
        self._known(req.robot_id)
        was = self.status[req.robot_id]
        self.status[req.robot_id] = req.status
        if was and not req.status:
            self._depart(req.robot_id)
            self.notify(Publish(RobotStatus(robot_id=req.robot_id, alive=False)))
        return EMPTY

    # -- world ---------------------------------------------------------------------
    def _take_scene(self) -> _Scene:
        """On the world thread: what the reads need of the World now."""
        w = self.world
        key = b"".join(bytes(memoryview(v)) for v in (w.goal, w.obstacles, w.active, w.removable))
        if self._layout is None or self._layout[0] != key:  # models rebuilt only when the layout changed
            self._layout = (key, Point(x=float(w.goal[0]), y=float(w.goal[1])), tuple(
                Obstacle(x=float(o[0]), y=float(o[1]), radius=float(o[2]), removable=bool(rem))
                for o, on, rem in zip(w.obstacles, w.active, w.removable) if on))
        x, y, a = w.pose
        return _Scene(round_index=w.round_index, steps=w.steps, box=Pose(x=float(x), y=float(y), theta=float(a)),
                      goal=self._layout[1], obstacles=self._layout[2])

    @_locked
    def view(self) -> EnvView:
        """A frozen copy of everything the read-only methods answer (`EnvView`)."""
        scene, last = self._scene, self.last_step
        return EnvView(config=self.config, robots=dict(self.robots), status=dict(self.status), poses=dict(self.poses),
                       ready=frozenset(self.ready), actions=dict(self.actions), members=frozenset(self.members),
                       round_index=self.round_index, step_index=self.step_index, round_done=self.round_done,
                       reached=last is not None and last.reached, last_actions=self.last_actions,
                       world_version=self.world_version, global_reward=self.global_reward, box=scene.box,
                       goal=scene.goal, obstacles=scene.obstacles)

    def world_event(self) -> WorldEvent:
        return self.view().world_event()

    def set_box_pose(self, req: SetBoxPose) -> Empty:
        """Place the box (observed mode, tests); refused where it would overlap or leave the world."""
        p = req.pose
        if not self.observe_box(p.x, p.y, p.theta):
            raise ServiceError(ErrorKind.BAD_REQUEST, f"box pose ({p.x:.1f}, {p.y:.1f}, {p.theta:.3f}) overlaps an "
                               "obstacle or leaves the world")
        return EMPTY

    # -- barrier -------------------------------------------------------------------
    def _stale(self, round_index: int, step: int) -> bool:
        """A call stating a round or step already finished: a retry whose first attempt got through."""
        current = self.round_index
        if round_index >= 0 and round_index != current:
            if round_index < current:
                return True
            raise ServiceError(ErrorKind.WRONG_PHASE,
                               f"round {round_index} has not begun (the env is in round {current})")
        if step > self.step_index:
            raise ServiceError(ErrorKind.WRONG_PHASE,
                               f"step {step} has not begun (the env is at step {self.step_index})")
        return 0 <= step < self.step_index

    @_locked
    def set_robot_action(self, req: SetRobotAction) -> Empty:
        self._known(req.robot_id)
        if self._stale(req.round, req.step):
            return EMPTY
        if not self.assembled:
            raise ServiceError(ErrorKind.WRONG_PHASE, f"only {len(self.robots)} of {self.n_robots} robots registered")
        self._member(req.robot_id)
        if req.robot_id in self.ready:
            if self.actions.get(req.robot_id) == req.action:
                return EMPTY  # the same call again (a retry)
            raise ServiceError(ErrorKind.WRONG_PHASE,
                               f"robot {req.robot_id} is already ready for step {self.step_index}; "
                               "its action cannot change")
        self.actions[req.robot_id] = req.action
        return EMPTY

    @_locked
    def set_robot_ready(self, req: RobotId) -> Empty:
        """Ready with an action: part of the step barrier. Ready while the round is over:
        the robot has learned from the last step; when all have, the next round starts."""
        self._known(req.robot_id)
        if self._stale(req.round, req.step):
            return EMPTY
        if not self.round_done and req.robot_id not in self.actions:
            raise ServiceError(ErrorKind.WRONG_PHASE,
                               f"robot {req.robot_id} is ready without an action (set_robot_action "
                               "first)")
        if not self.assembled:
            raise ServiceError(ErrorKind.WRONG_PHASE, f"only {len(self.robots)} of {self.n_robots} robots registered")
        if self.round_done:
            if req.step >= 0:
                return EMPTY  # a retried step call; the round-end readiness states no step
            if req.robot_id in self.members:
                self.ready.add(req.robot_id)
                self._maybe_advance()
            return EMPTY  # a robot that joined during the round's end starts with the next round
        self._member(req.robot_id)
        self.ready.add(req.robot_id)
        self._maybe_advance()  # the step runs on the world thread: a slow one delays no caller
        return EMPTY

    @_locked
    def report_step(self, req: StepReport) -> None:
        """``set_robot_action`` then ``set_robot_ready``, atomically: a refused report changes
        nothing (both checks pass before either records)."""
        self.set_robot_action(req)
        self.set_robot_ready(RobotId(robot_id=req.robot_id, round=req.round, step=req.step))

    @_locked
    def clear_all_robot_ready(self, req: Empty) -> Empty:
        self.ready.clear()
        self.actions.clear()
        return EMPTY

    @_locked
    def awake_robot(self, req: RobotId) -> Empty:
        self._known(req.robot_id)
        self.notify(Wake((req.robot_id,)))
        return EMPTY

    @_locked
    def awake_all_robots(self, req: Empty) -> Empty:
        self.notify(Wake(tuple(sorted(self.robots))))
        return EMPTY

    def observe_box(self, x: float, y: float, theta: float) -> bool:
        """Place the box (observed mode: the camera's pose replaces the env's own), if it is a
        possible pose; False, and nothing changed, if it overlaps an obstacle or leaves the world."""
        return self._call_world(lambda: self._place_box(x, y, theta))

    # -- on the world thread -------------------------------------------------------
    def _place_box(self, x: float, y: float, theta: float) -> bool:
        cfg, w = self.config, self.world
        if not pose_is_free(x, y, theta, cfg.box_length / 2, cfg.box_width / 2, cfg.width, cfg.height,
                            w.obstacles, w.active):
            return False
        w.pose[:] = (x, y, theta)
        scene = self._take_scene()
        with self._lock:
            self._scene = scene
        return True

    def _apply_step(self) -> None:
        """All robots ready: box response (eq 3.12-3.14), global reward (eq 3.18), next step.
        The World steps outside the lock; the bookkeeping takes the result under it, and the
        events go out after it (publishing may wait, e.g. for the camera in observed mode)."""
        with self._lock:
            joint = [self.actions[i] if i in self.members else ABSENT for i in range(self.n_robots)]
        result = self.world.step(joint)
        scene = self._take_scene()
        notices: list[Notice] = []
        with self._lock:
            self.stepping = False
            self._scene = scene
            self.last_step = result
            self.last_actions = tuple(joint)
            if result.obstacles_changed:
                self.world_version += 1
                notices.append(Publish(self.world_event()))
            self.global_reward = result.reward
            self.round_reward += result.reward
            self.members = self._team()  # robots that re-registered during this step join for the next
            event = StepEvent(round=scene.round_index, step=self.step_index, actions=tuple(joint),
                              reward=result.reward, r_distance=result.r_distance, r_rotation=result.r_rotation,
                              r_obstacle=result.r_obstacle, box=scene.box, goal=scene.goal, moved=result.moved,
                              reached=result.reached, done=result.done, world_version=self.world_version,
                              members=tuple(sorted(self.members)))
            notices.append(Publish(event))  # this step's awakeAllRobots: one message reaches the team
            self.step_index += 1
            if result.done:
                self.round_done = True
                notices.append(Publish(RoundEvent(round=scene.round_index, steps=scene.steps,
                                                  reached=result.reached, reward_sum=self.round_reward)))
            self.ready.clear()
            self.actions.clear()
        for notice in notices:
            self.notify(notice)

    def _next_round(self) -> None:
        """A new layout (§3.4.4), once every robot has learned from the last step; then the team is woken."""
        self.world.reset()
        scene = self._take_scene()
        with self._lock:
            self.stepping = False
            self._scene, self.round_index = scene, scene.round_index
            self.world_version += 1
            self.round_reward = 0.0
            self.step_index = 0
            self.round_done = False
            if self.assembled:
                self.members = self._team()  # robots that rejoined during the round's end take part
            self.ready.clear()
            self.actions.clear()
            notices: list[Notice] = [Publish(self.world_event()), Wake(tuple(sorted(self.members)))]
        for notice in notices:
            self.notify(notice)
