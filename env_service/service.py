"""The environment / synchronisation service: the thesis's ``envServer`` (Appendix,
envServerInterface) over a `World`.

It keeps the robot registry, the readiness barrier and the global reward; when the last
robot declares itself ready it applies the box response, clears readiness and publishes
the step (and the round's end). That one publication is the step's ``awakeAllRobots``
(DESIGN.md §5): every robot agent subscribes to the events. It never sees a Q-table.
Wake-ups and events go out through ``notify``, which the process wiring runs off the
request thread so no request handler ever calls another service.
"""

from __future__ import annotations

import threading
from typing import Callable


from env_service.dynamics import pose_is_free
from env_service.world import StepResult, World
from protocol.models import (ABSENT, EMPTY, BoolReply, BoxDimension, Empty, FloatReply, Obstacle, ObstacleList, Point,
                             PointReply, Pose, PoseList, PoseReply, RobotData, RobotDataList, RobotId, RobotIdReply,
                             RobotStatus, RobotStatusList, RoundEvent, RoundState, SetBoxPose, SetRobotAction,
                             SetRobotPose, SetRobotStatus, StepEvent, UrlList, WorldEvent)
from protocol.rpc import ServiceError

__all__ = ["EnvService", "Notice"]

# What the service asks its wiring to do after a request: ("wake", robot ids) or ("publish", event).
Notice = tuple[str, object]


class EnvService:
    def __init__(self, world: World, seed: int, notify: Callable[[Notice], None] | None = None) -> None:
        self.world = world
        self.n_robots = world.config.n_robots
        self.notify = notify or (lambda _n: None)
        self._lock = threading.RLock()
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

    # -- registry ------------------------------------------------------------------
    def _known(self, robot_id: int) -> None:
        if robot_id not in self.robots:
            raise ServiceError("unknown_robot", f"robot {robot_id} is not registered (known: {sorted(self.robots)})")

    def add_robot(self, req: RobotData) -> RobotIdReply:
        """Register a robot; a robot that died or left may register again (it rejoins at the next step)."""
        with self._lock:
            if req.robot_id in self.robots and req.robot_id not in self.departed:
                raise ServiceError("duplicate", f"robot {req.robot_id} is already registered")
            if not 0 <= req.robot_id < self.n_robots:
                raise ServiceError("bad_request", f"robot_id {req.robot_id} outside 0..{self.n_robots - 1} for a "
                                   f"{self.n_robots}-robot world")
            self.departed.discard(req.robot_id)
            self.robots[req.robot_id] = req
            self.status[req.robot_id] = req.status
            self.poses[req.robot_id] = req.pose
            if not self.assembled and len(self.robots) == self.n_robots:
                self.assembled = True
                self.members = self._team()
            elif self.assembled and not self.members:  # the whole team had gone: start again with this one
                self.members = self._team()
            return RobotIdReply(robot_id=req.robot_id)

    def _team(self) -> set[int]:
        return {i for i in self.robots if self.status[i] and i not in self.departed}

    def get_robot_url_list(self, req: Empty) -> UrlList:
        with self._lock:
            return UrlList(urls=tuple(self.robots[i].url for i in sorted(self.robots)))

    def get_robot_status_list(self, req: Empty) -> RobotStatusList:
        with self._lock:
            return RobotStatusList(statuses=tuple(RobotStatus(robot_id=i, alive=self.status[i]) for i in sorted(self.robots)))

    def get_robot_pose_list(self, req: Empty) -> PoseList:
        with self._lock:
            return PoseList(poses=tuple(self.poses[i] for i in sorted(self.robots)))

    def get_robot_data_list(self, req: Empty) -> RobotDataList:
        with self._lock:
            return RobotDataList(robots=tuple(self.robots[i].model_copy(update={"pose": self.poses[i],
                                                                              "status": self.status[i]})
                                              for i in sorted(self.robots)))

    def set_robot_pose(self, req: SetRobotPose) -> Empty:
        with self._lock:
            self._known(req.robot_id)
            self.poses[req.robot_id] = req.pose
            return EMPTY

    def mark_presence(self, robot_id: int, alive: bool) -> bool:
        """Liveliness says robot ``robot_id`` came or went; True if a registered robot's status changed.

        A robot that went leaves the team at once: its slot of this step becomes absent, and
        if every remaining member is already ready the step is applied now (the sequence
        re-forms from the robots that remain, §2.8)."""
        with self._lock:
            if robot_id not in self.robots or self.status[robot_id] == alive:
                return False
            self.status[robot_id] = alive
            if not alive:
                self.departed.add(robot_id)
                self.members.discard(robot_id)
                self.ready.discard(robot_id)
                self.actions.pop(robot_id, None)
                self._maybe_advance()
            return True

    def _maybe_advance(self) -> None:
        """Apply the step (or start the next round) once every member is ready."""
        if not self.members or not self.members <= self.ready:
            return
        if self.round_done:
            self.start_next_round()
            self.ready.clear()
            self.actions.clear()
            self.notify(("wake", tuple(sorted(self.members))))
        else:
            self._apply_step()

    def _member(self, robot_id: int) -> None:
        if robot_id in self.departed:
            raise ServiceError("not_member", f"robot {robot_id} left the team (it died or lost its link); "
                               "add_robot to rejoin")
        if robot_id not in self.members:
            raise ServiceError("wrong_phase", f"robot {robot_id} joins the team at the next step, not step "
                               f"{self.step_index}")

    def set_robot_status(self, req: SetRobotStatus) -> Empty:
        with self._lock:
            self._known(req.robot_id)
            self.status[req.robot_id] = req.status
            return EMPTY

    # -- world ---------------------------------------------------------------------
    def get_goal(self, req: Empty) -> PointReply:
        with self._lock:
            return PointReply(point=Point(x=float(self.world.goal[0]), y=float(self.world.goal[1])))

    def get_obstacle_group(self, req: Empty) -> ObstacleList:
        with self._lock:
            w = self.world
            return ObstacleList(obstacles=tuple(
                Obstacle(x=float(o[0]), y=float(o[1]), radius=float(o[2]), removable=bool(rem))
                for o, on, rem in zip(w.obstacles, w.active, w.removable) if on))

    def get_box_pose(self, req: Empty) -> PoseReply:
        with self._lock:
            x, y, a = self.world.pose
            return PoseReply(pose=Pose(x=float(x), y=float(y), theta=float(a)))

    def get_box_dimension(self, req: Empty) -> BoxDimension:
        cfg = self.world.config
        return BoxDimension(length=cfg.box_length, width=cfg.box_width)

    def get_detection_radius(self, req: Empty) -> FloatReply:
        return FloatReply(value=self.world.config.detection_radius)

    def get_global_reward(self, req: Empty) -> FloatReply:
        with self._lock:
            return FloatReply(value=self.global_reward)

    def set_box_pose(self, req: SetBoxPose) -> Empty:
        """Place the box (observed mode, tests); refused where it would overlap or leave the world."""
        p = req.pose
        if not self.observe_box(p.x, p.y, p.theta):
            raise ServiceError("bad_request", f"box pose ({p.x:.1f}, {p.y:.1f}, {p.theta:.3f}) overlaps an "
                               "obstacle or leaves the world")
        return EMPTY

    # -- barrier -------------------------------------------------------------------
    def _stale(self, round_index: int, step: int) -> bool:
        """A call stating a round or step already finished: a retry whose first attempt got through."""
        current = self.world.round_index
        if round_index >= 0 and round_index != current:
            if round_index < current:
                return True
            raise ServiceError("wrong_phase", f"round {round_index} has not begun (the env is in round {current})")
        if step > self.step_index:
            raise ServiceError("wrong_phase", f"step {step} has not begun (the env is at step {self.step_index})")
        return 0 <= step < self.step_index

    def set_robot_action(self, req: SetRobotAction) -> Empty:
        with self._lock:
            self._known(req.robot_id)
            if self._stale(req.round, req.step):
                return EMPTY
            if not self.assembled:
                raise ServiceError("wrong_phase", f"only {len(self.robots)} of {self.n_robots} robots registered")
            self._member(req.robot_id)
            if req.robot_id in self.ready:
                if self.actions.get(req.robot_id) == req.action:
                    return EMPTY  # the same call again (a retry)
                raise ServiceError("wrong_phase", f"robot {req.robot_id} is already ready for step {self.step_index}; "
                                   "its action cannot change")
            self.actions[req.robot_id] = req.action
            return EMPTY

    def set_robot_ready(self, req: RobotId) -> Empty:
        """Ready with an action: part of the step barrier. Ready while the round is over:
        the robot has learned from the last step; when all have, the next round starts."""
        with self._lock:
            self._known(req.robot_id)
            if self._stale(req.round, req.step):
                return EMPTY
            if not self.round_done and req.robot_id not in self.actions:
                raise ServiceError("wrong_phase", f"robot {req.robot_id} is ready without an action (set_robot_action "
                                   "first)")
            if not self.assembled:
                raise ServiceError("wrong_phase", f"only {len(self.robots)} of {self.n_robots} robots registered")
            if self.round_done:
                if req.step >= 0:
                    return EMPTY  # a retried step call; the round-end readiness states no step
                if req.robot_id in self.members:
                    self.ready.add(req.robot_id)
                    self._maybe_advance()
                return EMPTY  # a robot that joined during the round's end starts with the next round
            self._member(req.robot_id)
            self.ready.add(req.robot_id)
            self._maybe_advance()
            return EMPTY

    def all_robot_ready(self, req: Empty) -> BoolReply:
        with self._lock:
            return BoolReply(value=bool(self.members) and self.members <= self.ready)

    def clear_all_robot_ready(self, req: Empty) -> Empty:
        with self._lock:
            self.ready.clear()
            self.actions.clear()
            return EMPTY

    def awake_robot(self, req: RobotId) -> Empty:
        self._known(req.robot_id)
        self.notify(("wake", (req.robot_id,)))
        return EMPTY

    def awake_all_robots(self, req: Empty) -> Empty:
        self.notify(("wake", tuple(sorted(self.robots))))
        return EMPTY

    def world_event(self) -> WorldEvent:
        """The world as an observer joining now needs it (goal, obstacles, sizes, box)."""
        with self._lock:
            w, cfg = self.world, self.world.config
            x, y, a = w.pose
            return WorldEvent(round=w.round_index, step=self.step_index, world_version=self.world_version,
                              width=cfg.width, height=cfg.height, box_length=cfg.box_length,
                              box_width=cfg.box_width, detection_radius=cfg.detection_radius,
                              box=Pose(x=float(x), y=float(y), theta=float(a)),
                              goal=Point(x=float(w.goal[0]), y=float(w.goal[1])), goal_tolerance=cfg.goal_tolerance,
                              obstacles=self.get_obstacle_group(EMPTY).obstacles)

    def observe_box(self, x: float, y: float, theta: float) -> bool:
        """Place the box (observed mode: the camera's pose replaces the env's own), if it is a
        possible pose; False, and nothing changed, if it overlaps an obstacle or leaves the world."""
        with self._lock:
            cfg, w = self.world.config, self.world
            if not pose_is_free(x, y, theta, cfg.box_length / 2, cfg.box_width / 2, cfg.width, cfg.height,
                                w.obstacles, w.active):
                return False
            w.pose[:] = (x, y, theta)
            return True

    def get_round_state(self, req: Empty) -> RoundState:
        with self._lock:
            last = self.last_step
            return RoundState(round=self.world.round_index, step=self.step_index,
                              phase="round_over" if self.round_done else "choosing",
                              ready=tuple(sorted(self.ready)), done=self.round_done,
                              reached=bool(self.round_done and last is not None and last.reached),
                              last_actions=self.last_actions, world_version=self.world_version,
                              members=tuple(sorted(self.members)),
                              chosen=tuple(self.actions.get(i, ABSENT) for i in range(self.n_robots)))

    def _apply_step(self) -> None:
        """All robots ready: box response (eq 3.12-3.14), global reward (eq 3.18), next step."""
        joint = [self.actions[i] if i in self.members else ABSENT for i in range(self.n_robots)]
        w = self.world
        result = w.step(joint)
        self.last_step = result
        self.last_actions = tuple(joint)
        if result.obstacles_changed:
            self.world_version += 1
            self.notify(("publish", self.world_event()))
        self.global_reward = result.reward
        self.round_reward += result.reward
        self.members = self._team()  # robots that re-registered during this step join for the next
        x, y, a = w.pose
        event = StepEvent(round=w.round_index, step=self.step_index, actions=tuple(joint), reward=result.reward,
                          r_distance=result.r_distance, r_rotation=result.r_rotation, r_obstacle=result.r_obstacle,
                          box=Pose(x=float(x), y=float(y), theta=float(a)),
                          goal=Point(x=float(w.goal[0]), y=float(w.goal[1])), moved=result.moved,
                          reached=result.reached, done=result.done, world_version=self.world_version,
                          members=tuple(sorted(self.members)))
        self.notify(("publish", event))
        self.step_index += 1
        if result.done:
            self.round_done = True
            self.notify(("publish", RoundEvent(round=w.round_index, steps=w.steps, reached=result.reached,
                                               reward_sum=self.round_reward)))
        self.ready.clear()
        self.actions.clear()
        # the published StepEvent is this step's awakeAllRobots: one message reaches the team

    def start_next_round(self) -> None:
        """A new layout (§3.4.4); called by the wiring once the robots have learned from the last step."""
        with self._lock:
            self.world.reset()
            self.world_version += 1
            self.round_reward = 0.0
            self.step_index = 0
            self.round_done = False
            if self.assembled:
                self.members = self._team()  # robots that rejoined during the round's end take part
            self.notify(("publish", self.world_event()))


