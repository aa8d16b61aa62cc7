"""The environment / synchronisation service: the thesis's ``envServer`` (Appendix,
envServerInterface) over a `World`.

It keeps the robot registry, the readiness barrier and the global reward; when the last
robot declares itself ready it applies the box response, clears readiness and publishes
the step (and the round's end). That one publication is the step's ``awakeAllRobots``
(docs/architecture.md §5): every robot agent subscribes to the events. It never sees a
Q-table. Wake-ups and events go out through ``notify``.

One flow of control owns it (docs/architecture.md §6): the env's executor runs every call,
report and presence change one at a time, so nothing here takes a lock. The box response runs
where the last readiness lands; a world whose step takes long (the pymunk world) is stepped
elsewhere by ``step_world``, which hands the result back to the owner, and meanwhile the reads
answer from the scene the last step left. While it steps, the world is that thread's alone:
the step and the scene after it are taken there.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any, Callable, Literal, Sequence, TypeVar, get_args

from protocol.codec import Packed
from protocol.models import (ABSENT, EMPTY, BoolReply, BoxDimension, Empty, ErrorKind, FloatReply, Message, Obstacle,
                             ObstacleList, Point, PointReply, Pose, PoseList, PoseReply, RobotData, RobotDataList,
                             RobotId, RobotIdReply, RobotStatus, RobotStatusList, RoundEvent, RoundPhase, RoundState,
                             SetBoxPose, SetRobotAction, SetRobotPose, SetRobotStatus, StepEvent, StepQuery,
                             StepReport, UrlList, WorldEvent)
from transport.rpc import ServiceError
from world.dynamics import pose_is_free
from world.kinematic import StepResult, World

__all__ = ["EnvService", "Notice", "Publish", "Wake", "StepWorld", "step_here", "RejoinAt", "REJOIN_AT"]

log = logging.getLogger(__name__)

T = TypeVar("T")

# when a robot that left (it died, or its link dropped) and registered again takes part again
RejoinAt = Literal["round", "step"]
REJOIN_AT: tuple[str, ...] = get_args(RejoinAt)


@dataclass(frozen=True)
class Wake:
    """Call ``awake_me`` on these robots."""

    robots: tuple[int, ...]


@dataclass(frozen=True)
class Publish:
    """Publish this event on the env's events key."""

    event: Message | Packed


Notice = Wake | Publish  # what the service asks its wiring to do after a change

# run ``work`` (a world step, a new layout), then give its result to ``then`` on the service's owner
StepWorld = Callable[[Callable[[], T], Callable[[T], None]], None]


def step_here(work: Callable[[], T], then: Callable[[T], None]) -> None:
    """Step the world where the call lands (the kinematic world's step takes microseconds)."""
    then(work())


@dataclass(frozen=True)
class _Scene:
    """What the reads need of the World, taken after each change."""

    round_index: int
    steps: int
    box_at: tuple[float, float, float]  # x, y, θ: a Pose only when a read asks (not at every step)
    goal: Point
    obstacles: tuple[Obstacle, ...]

    @property
    def box(self) -> Pose:
        x, y, theta = self.box_at
        return Pose(x=x, y=y, theta=theta)


class EnvService:
    """``first_round`` and ``held``: an env restarted on its event log goes on with the round after
    the last one logged, and answers ``get_step_event`` for the steps of that round (`held`: the
    run that applied each and its event's fields). ``rejoin_at``: a robot that comes back takes part from the next round (the
    default: it plays rounds whole) or from the next step. ``env_run`` names this run of the env."""

    def __init__(self, world: World, seed: int, notify: Callable[[Notice], None] | None = None, *,
                 step_world: StepWorld = step_here, first_round: int = 0,
                 held: Sequence[tuple[str, dict[str, Any]]] = (), rejoin_at: RejoinAt = "round", env_run: str = "") -> None:
        if rejoin_at not in REJOIN_AT:
            raise ValueError(f"rejoin_at: {rejoin_at!r} is not one of {', '.join(REJOIN_AT)}")
        if first_round < 0:
            raise ValueError(f"first_round: must be >= 0, got {first_round}")
        self.rejoin_at, self.env_run = rejoin_at, env_run
        self.world = world
        self.config = world.config
        self.n_robots = world.config.n_robots
        self.notify = notify or (lambda _n: None)
        self._step_world = step_world
        self._layout: tuple[bytes, Point, tuple[Obstacle, ...]] | None = None  # the scene's goal and obstacles
        self.stepping = False  # a box response (or the next round's layout) is under way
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
        self._mid_step = False  # the whole team went during a step: it is void when the team is back
        # the events of this round's steps and the last round's, by round: the run that applied each, its fields
        self._held: dict[int, list[tuple[str, dict[str, Any]]]] = {}
        # and each robot's last step, however old: the one a robot away for rounds may not have heard back about
        self._last_pushed: dict[int, tuple[str, dict[str, Any]]] = {}
        for run, data in held:
            self._hold(run, data)
        self.world.seed_rounds(seed, first_round)
        self.world.reset()
        self.step_index = 0
        self._scene = self._take_scene()
        self.round_index = self._scene.round_index

    # -- registry ------------------------------------------------------------------
    def _known(self, robot_id: int) -> None:
        if robot_id not in self.robots:
            raise ServiceError(ErrorKind.UNKNOWN_ROBOT,
                               f"robot {robot_id} is not registered (known: {sorted(self.robots)})")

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
        log.info("robot %d %s (%d of %d registered)%s", req.robot_id, "rejoined" if rejoined else "registered",
                 len(self.robots), self.n_robots,
                 f": it plays from round {self.round_index + 1} on" if rejoined and self.assembled
                 and self.rejoin_at == "round" else "")
        self.status[req.robot_id] = req.status
        self.poses[req.robot_id] = req.pose
        if not self.assembled and len(self._team()) == self.n_robots:
            self.assembled = True
            self.members = self._team()
            voided = self._void_step()
            log.info("the team of %d is assembled: round %d %s%s", self.n_robots, self.round_index,
                     "goes on" if self.step_index else "starts",
                     f" at step {self.step_index} (step {self.step_index - 1} is void: the whole team had gone "
                     "during it)" if voided else "")
        return RobotIdReply(robot_id=req.robot_id)

    def _void_step(self) -> bool:
        """A team that assembles again in the middle of a round (all of it had gone) goes on at
        the next step number, with the world unmoved: what its robots sent for the step in progress
        before they went (a report, an action list, held back by the dropped link) is then stale
        everywhere, and cannot mix with the step played anew (a robot choosing against an old
        list could take an action its predecessor now takes, §4.2.1)."""
        gone_mid_step, self._mid_step = self._mid_step, False
        if not gone_mid_step or self.round_done:
            return False
        self.step_index += 1
        self.actions.clear()
        self.ready.clear()
        return True

    def _team(self) -> set[int]:
        return {i for i in self.robots if self.status[i] and i not in self.departed}

    def _re_form(self, round_start: bool = False) -> None:
        """The team of the next step: the robots alive and registered. A change is logged: the
        team goes on without a robot that died or left, and takes back one that registered again
        (at the next round's start, unless ``rejoin_at`` is ``step``)."""
        team = self._team() if round_start or self.rejoin_at == "step" else self._team() & self.members
        if team != self.members:
            self._log_team(team)
        self.members = team

    def _log_team(self, team: set[int]) -> None:
        log.info("round %d, step %d: the team is now robots %s of %d", self.round_index, self.step_index,
                 sorted(team), self.n_robots)

    def set_robot_pose(self, req: SetRobotPose) -> Empty:
        self._known(req.robot_id)
        self.poses[req.robot_id] = req.pose
        return EMPTY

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
        if robot_id in self.members:
            self.members.discard(robot_id)
            self._log_team(self.members)
        self.ready.discard(robot_id)
        self.actions.pop(robot_id, None)
        if self.assembled and not self._team():  # the whole team has gone: a new one assembles in full
            self.assembled = False
            self._mid_step = True
            log.info("every robot has left: the next team of %d starts when all of it has registered", self.n_robots)
        self._maybe_advance()

    def _maybe_advance(self) -> None:
        """Once every member is ready, apply the step (or start the next round)."""
        if self.stepping or not self.members or not self.members <= self.ready:
            return
        self.stepping = True
        if self.round_done:
            self._step_world(lambda: (self.world.reset(), self._take_scene())[1], self._round_started)
        else:
            joint = [self.actions[i] if i in self.members else ABSENT for i in range(self.n_robots)]
            self._step_world(lambda: self._step_and_look(joint), lambda done: self._stepped(joint, *done))

    def _not_departed(self, robot_id: int) -> None:
        """A robot the env let go hears that first, whatever else is wrong: it must register again."""
        if robot_id in self.departed:
            raise ServiceError(ErrorKind.NOT_MEMBER, f"robot {robot_id} left the team (it died or lost its link); "
                               "add_robot to rejoin")

    def _member(self, robot_id: int) -> None:
        self._not_departed(robot_id)
        if robot_id not in self.members:
            raise ServiceError(ErrorKind.WRONG_PHASE, f"robot {robot_id} joins the team at the next "
                               f"{self.rejoin_at}, not at step {self.step_index} of round {self.round_index}")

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

    def _step_and_look(self, joint: list[int]) -> tuple[StepResult, _Scene]:
        """The box response, and the scene after it: a step moves the goal never, and the obstacles
        only when its result says so, so the layout is looked at again only then."""
        result = self.world.step(joint)
        return result, self._take_scene(relayout=bool(result.obstacles_changed))

    # -- the reads: answered from the scene the last change left ---------------------
    def _take_scene(self, relayout: bool = True) -> _Scene:
        """``relayout`` False: the goal and the obstacles are the last scene's (the caller knows)."""
        w = self.world
        if relayout or self._layout is None:
            key = b"".join(bytes(memoryview(v)) for v in (w.goal, w.obstacles, w.active, w.removable))
            if self._layout is None or self._layout[0] != key:  # models rebuilt only when the layout changed
                self._layout = (key, Point(x=float(w.goal[0]), y=float(w.goal[1])), tuple(
                    Obstacle(x=float(o[0]), y=float(o[1]), radius=float(o[2]), removable=bool(rem))
                    for o, on, rem in zip(w.obstacles, w.active, w.removable) if on))
        x, y, a = w.pose.tolist()
        return _Scene(round_index=w.round_index, steps=w.steps, box_at=(x, y, a),
                      goal=self._layout[1], obstacles=self._layout[2])

    def get_goal(self, req: Empty) -> PointReply:
        return PointReply(point=self._scene.goal)

    def get_obstacle_group(self, req: Empty) -> ObstacleList:
        return ObstacleList(obstacles=self._scene.obstacles)

    def get_box_pose(self, req: Empty) -> PoseReply:
        return PoseReply(pose=self._scene.box)

    def get_box_dimension(self, req: Empty) -> BoxDimension:
        return BoxDimension(length=self.config.box_length, width=self.config.box_width)

    def get_detection_radius(self, req: Empty) -> FloatReply:
        return FloatReply(value=self.config.detection_radius)

    def get_global_reward(self, req: Empty) -> FloatReply:
        return FloatReply(value=self.global_reward)

    def get_robot_url_list(self, req: Empty) -> UrlList:
        return UrlList(urls=tuple(self.robots[i].url for i in sorted(self.robots)))

    def get_robot_status_list(self, req: Empty) -> RobotStatusList:
        return RobotStatusList(statuses=tuple(RobotStatus(robot_id=i, alive=self.status[i]) for i in sorted(self.robots)))

    def get_robot_pose_list(self, req: Empty) -> PoseList:
        return PoseList(poses=tuple(self.poses[i] for i in sorted(self.robots)))

    def get_robot_data_list(self, req: Empty) -> RobotDataList:
        return RobotDataList(robots=tuple(self.robots[i].model_copy(update={"pose": self.poses[i],
                                                                          "status": self.status[i]})
                                          for i in sorted(self.robots)))

    def all_robot_ready(self, req: Empty) -> BoolReply:
        return BoolReply(value=bool(self.members) and self.members <= self.ready)

    def _hold(self, run: str, data: dict[str, Any]) -> None:
        """Keep a step's event for `get_step_event`: this round's and the last round's, and each
        robot's last (a robot reports its next step only once it heard back about this one, so
        that is the only one it can miss)."""
        self._held.setdefault(data["round"], []).append((run, data))
        for i, action in enumerate(data["actions"]):
            if action != ABSENT:
                self._last_pushed[i] = (run, data)
        self._let_go(data["round"])

    def _let_go(self, round_index: int) -> None:
        for old in [r for r in self._held if r < round_index - 1]:
            del self._held[old]

    def get_step_event(self, req: StepQuery) -> StepEvent:
        """A step's event again, for a robot that lost its wake-up with its link (or the env's
        run before this one): what it learns from, exactly as it went out."""
        run = req.env_run or self.env_run
        candidates = [*self._held.get(req.round, []), *self._last_pushed.values()]
        found = [data for by, data in candidates if by == run and data["round"] == req.round
                 and data["step"] == req.step]
        if not found:
            raise ServiceError(ErrorKind.NOT_HELD, f"no event of round {req.round}, step {req.step} of env run "
                               f"{run!r} is held (this env, run {self.env_run!r}, holds rounds "
                               f"{sorted(self._held) or 'none'}): that step was never applied")
        return StepEvent.model_validate(found[-1])

    def get_round_state(self, req: Empty) -> RoundState:
        last = self.last_step
        return RoundState(round=self.round_index, step=self.step_index,
                          phase=RoundPhase.ROUND_OVER if self.round_done else RoundPhase.CHOOSING,
                          ready=tuple(sorted(self.ready)), done=self.round_done,
                          reached=bool(self.round_done and last is not None and last.reached),
                          last_actions=self.last_actions, world_version=self.world_version,
                          members=tuple(sorted(self.members)),
                          chosen=tuple(self.actions.get(i, ABSENT) for i in range(self.n_robots)),
                          env_run=self.env_run)

    def world_event(self) -> WorldEvent:
        """The world as an observer joining now needs it (goal, obstacles, sizes, box)."""
        cfg, scene = self.config, self._scene
        return WorldEvent(round=self.round_index, step=self.step_index, world_version=self.world_version,
                          width=cfg.width, height=cfg.height, box_length=cfg.box_length, box_width=cfg.box_width,
                          detection_radius=cfg.detection_radius, box=scene.box, goal=scene.goal,
                          goal_tolerance=cfg.goal_tolerance, obstacles=scene.obstacles)

    def set_box_pose(self, req: SetBoxPose) -> Empty:
        """Place the box (observed mode, tests); refused where it would overlap or leave the world."""
        p = req.pose
        if self.stepping:
            raise ServiceError(ErrorKind.WRONG_PHASE, "a box response is under way; place the box after it")
        if not self.observe_box(p.x, p.y, p.theta):
            raise ServiceError(ErrorKind.BAD_REQUEST, f"box pose ({p.x:.1f}, {p.y:.1f}, {p.theta:.3f}) overlaps an "
                               "obstacle or leaves the world")
        return EMPTY

    def observe_box(self, x: float, y: float, theta: float) -> bool:
        """Place the box (observed mode: the camera's pose replaces the env's own), if it is a
        possible pose; False, and nothing changed, if it overlaps an obstacle or leaves the world."""
        cfg, w = self.config, self.world
        if not pose_is_free(x, y, theta, cfg.box_length / 2, cfg.box_width / 2, cfg.width, cfg.height,
                            w.obstacles, w.active):
            return False
        w.pose[:] = (x, y, theta)
        self._scene = self._take_scene()
        return True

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

    def set_robot_action(self, req: SetRobotAction) -> Empty:
        self._set_action(req.robot_id, req.action, req.round, req.step)
        return EMPTY

    def _set_action(self, robot_id: int, action: int, round_index: int, step: int) -> None:
        self._known(robot_id)
        if self._stale(round_index, step):
            return
        self._not_departed(robot_id)
        if not self.assembled:
            raise ServiceError(ErrorKind.WRONG_PHASE, f"only {len(self.robots)} of {self.n_robots} robots registered")
        self._member(robot_id)
        if robot_id in self.ready:
            if self.actions.get(robot_id) == action:
                return  # the same call again (a retry)
            raise ServiceError(ErrorKind.WRONG_PHASE,
                               f"robot {robot_id} is already ready for step {self.step_index}; its action cannot "
                               "change")
        self.actions[robot_id] = action

    def set_robot_ready(self, req: RobotId) -> Empty:
        """Ready with an action: part of the step barrier. Ready while the round is over:
        the robot has learned from the last step; when all have, the next round starts."""
        self._set_ready(req.robot_id, req.round, req.step)
        return EMPTY

    def _set_ready(self, robot_id: int, round_index: int, step: int) -> None:
        self._known(robot_id)
        if self._stale(round_index, step):
            return
        self._not_departed(robot_id)
        if not self.round_done and robot_id not in self.actions:
            raise ServiceError(ErrorKind.WRONG_PHASE,
                               f"robot {robot_id} is ready without an action (set_robot_action first)")
        if not self.assembled:
            raise ServiceError(ErrorKind.WRONG_PHASE, f"only {len(self.robots)} of {self.n_robots} robots registered")
        if self.round_done:
            if step >= 0:
                return  # a retried step call; the round-end readiness states no step
            if robot_id in self.members:
                self.ready.add(robot_id)
                self._maybe_advance()
            return  # a robot that joined during the round's end starts with the next round
        self._member(robot_id)
        self.ready.add(robot_id)
        self._maybe_advance()

    def report_step(self, req: StepReport) -> None:
        """``set_robot_action`` then ``set_robot_ready`` from one message (a refusal of the
        first leaves nothing recorded)."""
        self._set_action(req.robot_id, req.action, req.round, req.step)
        self._set_ready(req.robot_id, req.round, req.step)

    def clear_all_robot_ready(self, req: Empty) -> Empty:
        self.ready.clear()
        self.actions.clear()
        return EMPTY

    def awake_robot(self, req: RobotId) -> Empty:
        self._known(req.robot_id)
        self.notify(Wake((req.robot_id,)))
        return EMPTY

    def awake_all_robots(self, req: Empty) -> Empty:
        self.notify(Wake(tuple(sorted(self.robots))))
        return EMPTY

    # -- after the world has stepped -------------------------------------------------
    def _stepped(self, joint: list[int], result: StepResult, scene: _Scene) -> None:
        """All robots were ready: the box response (eq 3.12-3.14) and the global reward (eq 3.18)
        are in ``result``, the world after it in ``scene``; the bookkeeping moves to the next step
        and the events go out."""
        self.stepping = False
        self._scene = scene
        self.last_step = result
        self.last_actions = actions = tuple(joint)
        notices: list[Notice] = []
        if result.obstacles_changed:
            self.world_version += 1
            notices.append(Publish(self.world_event()))
        self.global_reward = result.reward
        self.round_reward += result.reward
        self._re_form()  # robots that re-registered during this step join for the next
        (x, y, theta), goal = scene.box_at, scene.goal
        # our own world's numbers, as plain data: every receiver validates them, this process does not
        fields: dict[str, Any] = {
            "round": scene.round_index, "step": self.step_index, "actions": actions, "reward": result.reward,
            "r_distance": result.r_distance, "r_rotation": result.r_rotation, "r_obstacle": result.r_obstacle,
            "box": {"x": x, "y": y, "theta": theta}, "goal": {"x": goal.x, "y": goal.y},
            "moved": result.moved, "reached": result.reached, "done": result.done,
            "world_version": self.world_version, "members": tuple(sorted(self.members))}
        self._hold(self.env_run, fields)
        notices.append(Publish(Packed(StepEvent, fields)))  # this step's awakeAllRobots: one message reaches the team
        self.step_index += 1
        if result.done:
            self.round_done = True
            notices.append(Publish(RoundEvent(round=scene.round_index, steps=scene.steps, reached=result.reached,
                                              reward_sum=self.round_reward)))
        self.ready.clear()
        self.actions.clear()
        for notice in notices:
            self.notify(notice)

    def _round_started(self, scene: _Scene) -> None:
        """A new layout (§3.4.4), once every robot has learned from the last step; then the team is woken."""
        self.stepping = False
        self._scene, self.round_index = scene, scene.round_index
        self._let_go(self.round_index)
        self.world_version += 1
        self.round_reward = 0.0
        self.step_index = 0
        self.round_done = False
        if self.assembled:
            self._re_form(round_start=True)  # robots that rejoined during the last round take part
        self.ready.clear()
        self.actions.clear()
        self.notify(Publish(self.world_event()))
        self.notify(Wake(tuple(sorted(self.members))))
