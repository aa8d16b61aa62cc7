"""A robot agent: the thesis's ``robot`` thread with its ``robotServer`` (Appendix,
robotServerInterface), running the step protocol of DESIGN.md §5 against the env.

The agent sleeps in `become_waiting(timeout)` until a peer hands it the action list
(sequential SQKF) or the env's step event wakes it after a box response; the event also
carries what it learns from. It never waits forever: on a timeout it asks the env where
the round stands (`get_round_state`) and reads the reward and box pose itself, so a lost
wake-up costs one timeout, not the run.
"""

from __future__ import annotations

import math
import queue
import threading
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from protocol.actions import contact_point_world, push_direction_world
from protocol.codec import DecodeError, decode, peek_schema
from protocol.interfaces import ENV_INTERFACE, ROBOT_INTERFACE
from protocol.keys import Keys
from protocol.models import (EMPTY, ActionList, BoolReply, Empty, Pose, PoseReply, RobotData, RobotId, RobotState,
                             RoundState, SetRobotAction, StepEvent)
from protocol.rpc import Client
from protocol.transport import Transport
from robot_agent.learners import Learner
from robot_agent.perception import state_of
from robot_agent.planning.arbitrator import PLANNING, Arbitrator

if TYPE_CHECKING:
    from robot_agent.bodies import Body
    from robot_agent.planning.box_planner import BoxPlanner

__all__ = ["RobotAgent", "RobotServer", "AgentStats"]


@dataclass(frozen=True)
class StepOutcome:
    """What a robot learns from after a box response (from the step event, or read back)."""

    actions: tuple[int, ...]
    reward: float
    box: tuple[float, float, float]
    reached: bool
    done: bool
    world_version: int


@dataclass
class AgentStats:
    rounds: int = 0
    steps: int = 0
    lost_wakeups: int = 0


class RobotServer:
    """robotServerInterface: what peers and the env may call on this robot."""

    def __init__(self, agent: "RobotAgent") -> None:
        self.agent = agent

    def receive_robot_action_list(self, req: ActionList) -> Empty:
        self.agent.modi_robot_action_list(req)
        return EMPTY

    def get_pose(self, req: Empty) -> PoseReply:
        return PoseReply(pose=self.agent.pose)

    def awake_me(self, req: Empty) -> BoolReply:
        return BoolReply(value=self.agent.awake_me())

    def is_sleeping(self, req: Empty) -> BoolReply:
        return BoolReply(value=self.agent.am_sleeping())


class RobotAgent:
    """One robot: registers, then plays rounds with its learner until told to stop."""

    def __init__(self, robot_id: int, learner: Learner, transport: Transport, keys: Keys, n_robots: int, *,
                 force: float = 10.0, wait_timeout: float = 2.0, rpc_timeout: float = 2.0,
                 arbitrator: "Arbitrator | None" = None, planner: "BoxPlanner | None" = None,
                 body: "Body | None" = None) -> None:
        """``arbitrator``: §2.5's switch between learning and the leader's planning (sequential
        protocol only); ``planner``: given to the leader (robot 0), who plans for the team."""
        if arbitrator is not None and not learner.sequential:
            raise ValueError("arbitrator: the learning/planning switch runs on the sequential (SQKF) protocol")
        self.robot_id = robot_id
        self.learner = learner
        self.transport = transport
        self.keys = keys
        self.n_robots = n_robots
        self.force = force
        self.wait_timeout = wait_timeout
        self.pose = Pose(x=0.0, y=0.0)
        self.env = Client(transport, ENV_INTERFACE, keys.env_rpc, timeout=rpc_timeout)
        self.next_robot = (Client(transport, ROBOT_INTERFACE, lambda m: keys.robot_rpc(robot_id + 1, m),
                                  timeout=rpc_timeout) if robot_id + 1 < n_robots else None)
        self._inbox: queue.SimpleQueue[tuple[str, object]] = queue.SimpleQueue()  # C, lock-light: on the RPC path
        self._sleeping = threading.Event()
        self._stop = threading.Event()
        self._early: list[ActionList] = []  # lists that arrived while waiting for the env
        self.stats = AgentStats()
        self._radius = 0.0
        self._cached_version: int | None = None
        self._goal: tuple[float, float] = (0.0, 0.0)
        self._obstacles = np.zeros((0, 3))
        self._box: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self.last_action = -1
        self.round = -1
        self.step = -1
        self.arbitrator, self.planner = arbitrator, planner
        self.body = body  # None or a SimBody: the env's world carries out the push
        self.planned_steps = 0
        self._events = transport.subscribe(keys.env_events, self._on_event)

    # -- the robot thread's own methods (thesis: becomeWaiting, awakeMe, amSleeping, modiRobotActionList)
    def become_waiting(self, timeout: float) -> tuple[str, object] | None:
        """Sleep until woken or ``timeout`` seconds pass (None)."""
        self._sleeping.set()
        try:
            return self._inbox.get(timeout=timeout)
        except queue.Empty:
            return None
        finally:
            self._sleeping.clear()

    def awake_me(self) -> bool:
        was = self._sleeping.is_set()
        self._inbox.put(("wake", None))
        return was

    def am_sleeping(self) -> bool:
        return self._sleeping.is_set()

    def modi_robot_action_list(self, action_list: ActionList) -> None:
        self._inbox.put(("list", action_list))

    def stop(self) -> None:
        self._stop.set()
        self._inbox.put(("stop", None))

    def close(self) -> None:
        self.stop()
        self._events.close()

    def state(self) -> RobotState:
        """What this robot publishes for observers (DESIGN §5 ``robot/<id>/state``)."""
        return RobotState(robot_id=self.robot_id, alive=not self._stop.is_set(), sleeping=self.am_sleeping(),
                          pose=self.pose, last_action=self.last_action, force=self.force, round=self.round,
                          step=self.step)

    def _on_event(self, key: str, payload: bytes) -> None:
        """A step event wakes this robot (the env's awakeAllRobots after a box response)."""
        try:
            if peek_schema(payload)[0] == StepEvent.__name__:
                self._inbox.put(("step", decode(payload, StepEvent)))
        except DecodeError:
            pass  # someone else's traffic; a lost wake-up is recovered by get_round_state

    # -- protocol --------------------------------------------------------------------
    def register(self) -> int:
        reply = self.env.call("add_robot", RobotData(robot_id=self.robot_id, url=self.keys.robot_prefix(self.robot_id),
                                                     force=self.force))
        self._radius = self.env.call("get_detection_radius").value
        return reply.robot_id

    def wait_for_team(self, timeout: float) -> None:
        """Block until every robot of the team has registered (so every peer is serving)."""
        import time

        deadline = time.monotonic() + timeout
        while len(self.env.call("get_robot_url_list").urls) < self.n_robots:
            if time.monotonic() > deadline or self._stop.is_set():
                raise TimeoutError(f"robot {self.robot_id}: the team of {self.n_robots} did not assemble "
                                   f"within {timeout:.0f} s")
            time.sleep(0.05)

    def observe(self, world_version: int | None = None,
                box: tuple[float, float, float] | None = None) -> int:
        """The state code from the box pose (read from the env unless given), goal and
        obstacles. Goal and obstacles are re-read only when the env's ``world_version``
        says they changed."""
        if box is None:
            p = self.env.call("get_box_pose").pose
            box = (p.x, p.y, p.theta)
        self._box = box
        if world_version is None or world_version != self._cached_version:
            goal = self.env.call("get_goal").point
            obstacles = self.env.call("get_obstacle_group").obstacles
            self._goal = (goal.x, goal.y)
            self._obstacles = np.array([[o.x, o.y, o.radius] for o in obstacles], dtype=np.float64).reshape(-1, 3)
            self._cached_version = world_version
        return state_of(box, self._goal, self._obstacles, self._radius)

    def _round_state(self) -> RoundState:
        return self.env.call("get_round_state")

    def _await_list(self, step: int) -> ActionList:
        """The action list of robots 0..i−1 for ``step`` (sequential protocol)."""
        for i, early in enumerate(self._early):
            if early.step == step:
                return self._early.pop(i)
        while not self._stop.is_set():
            event = self.become_waiting(self.wait_timeout)
            if event is None:
                self.stats.lost_wakeups += 1
                continue
            kind, data = event
            if kind == "list" and isinstance(data, ActionList) and data.step == step:
                return data
        raise InterruptedError

    def _took(self, action: int, round_index: int, step: int) -> None:
        """Carry the push out (a real body drives there and pushes); then where this robot
        stands: its body's odometry, or the contact point of its push, facing along it (Fig 3.16)."""
        if self.body is not None:
            self.body.carry_out(action, self._box)
        where = self.body.pose() if self.body is not None else None
        if where is None:
            x, y = contact_point_world(self._box, action)
            dx, dy = push_direction_world(self._box, action)
            where = (x, y, math.atan2(dy, dx))
        self.pose = Pose(x=where[0], y=where[1], theta=where[2])
        self.last_action, self.round, self.step = action, round_index, step

    def _plan(self, received: ActionList | None) -> tuple[int, ...] | None:
        """The team's planned joint action this step, if planning holds the decision rights."""
        if received is not None:
            return tuple(received.actions) if received.planned else None
        if self.arbitrator is None or self.arbitrator.mode != PLANNING:
            return None
        if self.planner is None:
            raise RuntimeError(f"robot {self.robot_id}: planning was switched on but this robot has no planner "
                               "(the leader, robot 0, plans)")
        # the leader fuses what the team senses: in simulation every robot reads the same obstacle group
        return self.planner.plan(self._box, self._goal, self._obstacles)

    def _next_event(self) -> tuple[str, object] | None:
        """The next inbox event, with action lists for a later step set aside; None on a timeout."""
        while True:
            if self._stop.is_set():
                raise InterruptedError
            event = self.become_waiting(self.wait_timeout)
            if event is None:
                self.stats.lost_wakeups += 1
                return None
            if event[0] == "list" and isinstance(event[1], ActionList):
                self._early.append(event[1])  # the next step's list came before this step's event
                continue
            return event

    def _await_outcome(self, step: int, round_index: int) -> StepOutcome:
        """Sleep until the box response of ``step``: its event, or, after a lost wake-up, the
        round state, reward and box pose read from the env."""
        while True:
            event = self._next_event()
            if event is not None and event[0] == "step":
                ev = event[1]
                if isinstance(ev, StepEvent) and ev.step == step and ev.round == round_index:
                    return StepOutcome(ev.actions, ev.reward, (ev.box.x, ev.box.y, ev.box.theta), ev.reached,
                                       ev.done, ev.world_version)
                continue  # a stale event of an earlier step
            state = self._round_state()
            if state.step > step or state.done or state.round != round_index:
                box = self.env.call("get_box_pose").pose
                return StepOutcome(state.last_actions, self.env.call("get_global_reward").value,
                                   (box.x, box.y, box.theta), state.reached, state.done, state.world_version)

    def _await_round(self, round_index: int) -> None:
        """Sleep until the env has started the round after ``round_index`` (it wakes every robot)."""
        while self._round_state().round == round_index:
            self._next_event()

    def play_round(self) -> None:
        """One round of the step protocol; returns after the next round has started."""
        lr = self.learner
        lr.start_round()
        start = self._round_state()
        s = self.observe(start.world_version)
        step = start.step
        while True:
            if lr.sequential:
                received = self._await_list(step) if self.robot_id > 0 else None
                plan = self._plan(received)
                if plan is not None:  # the leader decides for the team (§2.5): take my place in its plan
                    action = plan[self.robot_id]
                    self.planned_steps += 1
                    handed = ActionList(actions=plan, is_initial_action=self.robot_id == 0, step=step, planned=True)
                else:
                    prefix = received.actions if received is not None else ()
                    action = lr.select(s, prefix)
                    handed = ActionList(actions=(*prefix, action), is_initial_action=self.robot_id == 0, step=step)
                if self.next_robot is not None:
                    self.next_robot.call("receive_robot_action_list", handed)
            else:
                action = lr.select(s, ())
            self._took(action, start.round, step)
            self.env.call("set_robot_action", SetRobotAction(robot_id=self.robot_id, action=action))
            self.env.call("set_robot_ready", RobotId(robot_id=self.robot_id))
            outcome = self._await_outcome(step, start.round)
            s2 = self.observe(outcome.world_version, outcome.box)
            if self.arbitrator is not None:
                self.arbitrator.observe(outcome.box, self._goal)
            lr.learn(s, outcome.actions, outcome.reward, s2, outcome.reached)
            self.stats.steps += 1
            s, step = s2, step + 1
            if outcome.done:
                self.env.call("set_robot_ready", RobotId(robot_id=self.robot_id))  # learned from the last step
                self._await_round(start.round)
                self.stats.rounds += 1
                return

    def run(self, rounds: int) -> AgentStats:
        for _ in range(rounds):
            if self._stop.is_set():
                break
            try:
                self.play_round()
            except InterruptedError:
                break
        return self.stats
