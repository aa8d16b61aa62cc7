"""A robot agent: the thesis's ``robot`` thread with its ``robotServer`` (Appendix,
robotServerInterface), running the step protocol of DESIGN.md §5 against the env.

The agent sleeps in `become_waiting(timeout)` until a peer hands it the action list
(sequential SQKF) or the env's step event wakes it after a box response; the event also
carries what it learns from. It never waits forever: on a timeout it asks the env where
the round stands (`get_round_state`) and reads the reward and box pose itself, so a lost
wake-up costs one timeout, not the run.
"""

from __future__ import annotations

import queue
import threading
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable


from protocol.actions import N_ACTIONS
from protocol.codec import DecodeError, decode, peek_schema
from protocol.interfaces import ENV_INTERFACE, ROBOT_INTERFACE
from protocol.keys import Keys
from protocol.models import (ABSENT, EMPTY, ActionList, BoolReply, Empty, ErrorKind, Pose, PoseReply, RobotData,
                             RobotId, RobotState, RobotStatus, RoundState, SetRobotAction, StepEvent)
from protocol.rpc import Client, RemoteError, Unreachable
from protocol.transport import Transport
from robot_agent.bodies import Body, SimBody
from robot_agent.inbox import (ENV_GONE, STOP_REQUESTED, WAKE_UP, EnvGone, InboxEvent, ListArrived, StepArrived,
                               Stopped, StopRequested, TeammateStatus, WakeUp)
from robot_agent.learners import Learner
from robot_agent.observation import Observation
from robot_agent.planning.arbitrator import PLANNING, Arbitrator
from robot_agent.team_order import TeamOrder

if TYPE_CHECKING:
    from robot_agent.planning.box_planner import BoxPlanner

__all__ = ["RobotAgent", "RobotServer", "AgentStats", "EnvLost", "Stopped", "fill_absent"]


class EnvLost(Exception):
    """The env service went away mid-round (its liveliness token was deleted)."""


def fill_absent(actions: tuple[int, ...]) -> tuple[int, ...]:
    """The joint action as a Q-table index sees it: each absent robot's slot (−1) takes the
    lowest action no other robot in the tuple took, so the SQKF prefix stays a tuple of
    distinct actions (§4.2.1). The world applied no force for that slot."""
    if ABSENT not in actions:
        return actions
    used = {a for a in actions if a != ABSENT}
    out = []
    for a in actions:
        if a == ABSENT:
            a = next((k for k in range(N_ACTIONS) if k not in used), 0)  # all taken: only non-SQKF teams, repeats fine
            used.add(a)
        out.append(a)
    return tuple(out)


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
    recovered_lists: int = 0  # action lists rebuilt from the env's record (the sender died or the list was lost)
    rejoins: int = 0  # re-registrations after the env came back or after being dropped from the team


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
                 force: float = 10.0, wait_timeout: float = 2.0, rpc_timeout: float = 2.0, rpc_retries: int = 2,
                 arbitrator: "Arbitrator | None" = None, planner: "BoxPlanner | None" = None,
                 body: Body | None = None) -> None:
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
        scoped = {m.name for m in ENV_INTERFACE.methods if m.robot_scoped}  # called on this robot's own key
        self.env = Client(transport, ENV_INTERFACE,
                          lambda m: keys.env_robot_rpc(m, robot_id) if m in scoped else keys.env_rpc(m),
                          timeout=rpc_timeout, retries=rpc_retries)
        self._peers = {j: Client(transport, ROBOT_INTERFACE, (lambda m, j=j: keys.robot_rpc(j, m)),
                                 timeout=rpc_timeout, retries=rpc_retries) for j in range(robot_id + 1, n_robots)}
        self._inbox: queue.SimpleQueue[InboxEvent] = queue.SimpleQueue()  # C, lock-light: on the RPC path
        self._sleeping = threading.Event()
        self._stop = threading.Event()
        self._early: list[ActionList] = []  # lists that arrived while waiting for the env
        self.team = TeamOrder(robot_id, n_robots)  # the team of the current step, in sequence order
        self._env_up = threading.Event()
        self._env_up.set()
        self._used: tuple[int, ...] = ()  # the prefix this robot chose against, plus its own action
        self.stats = AgentStats()
        self.seen = Observation(self.env)  # box, goal and obstacles as of the last step
        self.last_action = -1
        self.round = -1
        self.step = -1
        self.arbitrator, self.planner = arbitrator, planner
        self.body: Body = body if body is not None else SimBody()  # what carries out the pushes
        self.planned_steps = 0
        self._events = transport.subscribe(keys.env_events, self._on_event)

    # -- the robot thread's own methods (thesis: becomeWaiting, awakeMe, amSleeping, modiRobotActionList)
    def become_waiting(self, timeout: float) -> InboxEvent | None:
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
        self._inbox.put(WAKE_UP)
        return was

    def am_sleeping(self) -> bool:
        return self._sleeping.is_set()

    def modi_robot_action_list(self, action_list: ActionList) -> None:
        self._inbox.put(ListArrived(action_list))

    @property
    def stopping(self) -> bool:
        return self._stop.is_set()

    def stop(self) -> None:
        self._stop.set()
        self._inbox.put(STOP_REQUESTED)

    def close(self) -> None:
        self.stop()
        self._events.close()

    def state(self) -> RobotState:
        """What this robot publishes for observers (DESIGN §5 ``robot/<id>/state``)."""
        clients = [self.env] + list(self._peers.values())
        return RobotState(robot_id=self.robot_id, alive=not self._stop.is_set(), sleeping=self.am_sleeping(),
                          pose=self.pose, last_action=self.last_action, force=self.force, round=self.round,
                          step=self.step, retries=sum(c.retried for c in clients),
                          timeouts=sum(c.unreachable for c in clients), lost_wakeups=self.stats.lost_wakeups,
                          rejoins=self.stats.rejoins)

    def _on_event(self, key: str, payload: bytes) -> None:
        """A step event wakes this robot (the env's awakeAllRobots after a box response); a
        teammate's status change wakes it too, so a waiting robot re-forms the sequence."""
        try:
            name = peek_schema(payload)[0]
            if name == StepEvent.__name__:
                self._inbox.put(StepArrived(decode(payload, StepEvent)))
            elif name == RobotStatus.__name__:
                self._inbox.put(TeammateStatus(decode(payload, RobotStatus)))
        except DecodeError:
            pass  # someone else's traffic; a lost wake-up is recovered by get_round_state

    def env_presence(self, alive: bool) -> None:
        """The env's liveliness token came or went (called from the process's watch)."""
        if alive:
            self._env_up.set()
        else:
            self._env_up.clear()
            self._inbox.put(ENV_GONE)

    # -- protocol --------------------------------------------------------------------
    def register(self) -> int:
        if self._stop.is_set():
            raise Stopped
        reply = self.env.call("add_robot", RobotData(robot_id=self.robot_id, url=self.keys.robot_prefix(self.robot_id),
                                                     force=self.force))
        self.seen.read_radius()
        return reply.robot_id

    def wait_for_team(self, timeout: float) -> None:
        """Block until every robot of the team has registered (so every peer is serving)."""
        deadline = time.monotonic() + timeout
        while len(self.env.call("get_robot_url_list").urls) < self.n_robots:
            if self._stop.is_set():
                raise Stopped
            if time.monotonic() > deadline:
                raise TimeoutError(f"robot {self.robot_id}: the team of {self.n_robots} did not assemble "
                                   f"within {timeout:.0f} s")
            time.sleep(0.05)

    def _round_state(self) -> RoundState:
        return self.env.call("get_round_state")

    # -- the sequence of this step ---------------------------------------------------
    def _list_from_env(self, step: int, round_index: int) -> ActionList | None:
        """After a timeout or a teammate's death: the list rebuilt from the env's record of this
        step, once every member before this robot has set its action; else None (wait on)."""
        state = self._round_state()
        if state.round != round_index or state.step != step or state.done:
            raise _StepPassed
        self.team.update(state.members)
        if self.robot_id not in state.members:
            raise _StepPassed  # dropped from the team (it thought this robot died): rejoin
        before = [m for m in state.members if m < self.robot_id]
        if any(state.chosen[m] == ABSENT for m in before):
            return None
        self.stats.recovered_lists += 1
        prefix = tuple(state.chosen[j] if j in state.members else ABSENT for j in range(self.robot_id))
        return ActionList(actions=prefix, is_initial_action=not before, step=step)

    def _await_list(self, step: int, round_index: int) -> ActionList:
        """The action list of the members before this robot for ``step`` (sequential protocol).
        A lost list, or a sender that died holding it, costs one wait: then the list is rebuilt
        from the env (each robot sets its action at the env after handing the list on)."""
        while True:
            self._early = [e for e in self._early if e.step < 0 or e.step >= step]  # duplicates of old lists
            for i, early in enumerate(self._early):
                if early.step == step:
                    return self._early.pop(i)
            if self.team.predecessor() is None:  # the leader left: this robot now starts the sequence
                return ActionList(actions=(ABSENT,) * self.robot_id, is_initial_action=True, step=step)
            event = self._next_event()
            if event is None or isinstance(event, (TeammateStatus, StepArrived)):
                rebuilt = self._list_from_env(step, round_index)
                if rebuilt is not None:
                    return rebuilt

    def _hand_on(self, handed: ActionList) -> None:
        """Give the list to the next member; if it is unreachable, its successor rebuilds the
        list from the env after a wait (so a dead teammate never blocks the sequence)."""
        nxt = self.team.successor()
        if nxt is None:
            return
        if not handed.planned:  # members between this robot and the next left: their slots are absent
            handed = handed.model_copy(update={"actions": handed.actions + (ABSENT,) * (nxt - len(handed.actions))})
        try:
            self._peers[nxt].call("receive_robot_action_list", handed)
        except RemoteError:
            pass

    def _took(self, action: int, round_index: int, step: int) -> None:
        """Carry the push out (a real body drives there and pushes) and stand where the body says."""
        where = self.body.carry_out(action, self.seen.box)
        self.pose = Pose(x=where[0], y=where[1], theta=where[2])
        self.last_action, self.round, self.step = action, round_index, step

    def _plan(self, received: ActionList | None) -> tuple[int, ...] | None:
        """The team's planned joint action this step, if planning holds the decision rights."""
        if received is not None:
            return tuple(received.actions) if received.planned else None
        if self.arbitrator is None or self.arbitrator.mode != PLANNING or self.planner is None:
            return None  # only the leader (robot 0) carries a planner; without it the team learns
        # the leader fuses what the team senses: in simulation every robot reads the same obstacle group
        return self.planner.suggest(self.seen.box, self.seen.goal, self.seen.obstacles)

    def _next_event(self) -> InboxEvent | None:
        """The next inbox event, with action lists set aside in ``_early``; None on a timeout."""
        if self._stop.is_set():
            raise Stopped
        event = self.become_waiting(self.wait_timeout)
        if event is None:
            self.stats.lost_wakeups += 1
            return None
        if isinstance(event, StopRequested):
            raise Stopped
        if isinstance(event, EnvGone):
            raise EnvLost
        if isinstance(event, ListArrived):
            self._early.append(event.actions)  # the next step's list may come before this step's event
        elif isinstance(event, StepArrived):
            self.team.update(event.event.members)
        elif isinstance(event, TeammateStatus) and not event.status.alive:
            self.team.drop(event.status.robot_id)
        return event

    def _await_outcome(self, step: int, round_index: int) -> StepOutcome:
        """Sleep until the box response of ``step``: its event, or, after a lost wake-up, the
        round state, reward and box pose read from the env."""
        while True:
            event = self._next_event()
            if isinstance(event, StepArrived):
                ev = event.event
                if ev.step == step and ev.round == round_index:
                    return StepOutcome(ev.actions, ev.reward, (ev.box.x, ev.box.y, ev.box.theta), ev.reached,
                                       ev.done, ev.world_version)
                continue  # a stale event of an earlier step
            if isinstance(event, (ListArrived, TeammateStatus)):
                continue
            state = self._round_state()
            if state.step > step or state.done or state.round != round_index:
                self.team.update(state.members)
                box = self.env.call("get_box_pose").pose
                return StepOutcome(state.last_actions, self.env.call("get_global_reward").value,
                                   (box.x, box.y, box.theta), state.reached, state.done, state.world_version)

    def _await_round(self, round_index: int) -> None:
        """Sleep until the env has started the round after ``round_index`` (it wakes every robot)."""
        while self._round_state().round == round_index:
            self._next_event()

    def _await_membership(self, round_index: int) -> StepEvent | RoundState | None:
        """A robot that (re)joined mid-round waits for the step event that takes it into the
        team (or a round state that shows it is in); None when the round ended first (it
        starts with the next round)."""
        while True:
            event = self._next_event()
            if isinstance(event, StepArrived):
                ev = event.event
                if ev.round == round_index and ev.done:
                    return None
                if ev.round == round_index and self.robot_id in ev.members:
                    return ev
            elif event is None or isinstance(event, WakeUp):
                state = self._round_state()
                if state.round != round_index or state.done:
                    return None
                if self.robot_id in state.members:
                    return state

    def _choose(self, step: int, round_index: int, s: int) -> int:
        """This robot's action for ``step``: its place in the leader's plan, or its learner's
        choice given the actions before it (sequential), or on its own (independent, team)."""
        lr = self.learner
        if not lr.sequential:
            self._used = ()
            return lr.select(s, ())
        received = self._await_list(step, round_index) if self.team.predecessor() is not None else None
        plan = self._plan(received)
        if plan is not None:  # the leader decides for the team (§2.5): take my place in its plan
            action = plan[self.robot_id]
            self.planned_steps += 1
            handed = ActionList(actions=plan, is_initial_action=self.team.predecessor() is None, step=step,
                                planned=True)
            self._used = fill_absent(tuple(plan[: self.robot_id + 1]))
        else:
            prefix = tuple(received.actions[: self.robot_id]) if received is not None else ()
            prefix = prefix + (ABSENT,) * (self.robot_id - len(prefix))  # members before me that left
            seen_as = fill_absent(prefix)
            action = lr.select(s, seen_as)
            handed = ActionList(actions=(*prefix, action), is_initial_action=self.team.predecessor() is None,
                                step=step)
            self._used = (*seen_as, action)
        self._hand_on(handed)
        return action

    def _joint_for_learning(self, actions: tuple[int, ...]) -> tuple[int, ...]:
        """The step's joint action with this robot's own view of the prefix it chose against
        (a list rebuilt after a death may differ from the env's record) and absent slots filled."""
        joint = list(actions) if len(actions) == self.n_robots else [ABSENT] * self.n_robots
        joint[: len(self._used)] = self._used
        if not self._used:
            joint[self.robot_id] = self.last_action
        return fill_absent(tuple(joint))

    def play_round(self) -> None:
        """One round of the step protocol; returns after the next round has started."""
        lr = self.learner
        lr.start_round()
        if self.arbitrator is not None:
            self.arbitrator.start_round()
        if self.planner is not None:
            self.planner.start_round()
        start = self._round_state()
        self.team.update(start.members)
        s = self.seen.state(start.world_version)
        step = start.step
        ended = start.done  # the round ended here (not moved on without this robot)
        while not ended:
            if self.robot_id not in self.team:
                joined = self._await_membership(start.round)
                if joined is None:
                    ended = self._round_state().round == start.round
                    break
                if isinstance(joined, StepEvent):
                    self.team.update(joined.members)
                    s = self.seen.state(joined.world_version, (joined.box.x, joined.box.y, joined.box.theta))
                    step = joined.step + 1
                else:
                    self.team.update(joined.members)
                    s, step = self.seen.state(joined.world_version), joined.step
                continue
            try:
                action = self._choose(step, start.round, s)
            except _StepPassed:
                state = self._round_state()
                if state.round != start.round or state.done:
                    ended = state.round == start.round
                    break
                self.team.update(state.members)
                s, step = self.seen.state(state.world_version), state.step
                continue
            self._took(action, start.round, step)
            self.env.call("set_robot_action", SetRobotAction(robot_id=self.robot_id, action=action,
                                                             round=start.round, step=step))
            self.env.call("set_robot_ready", RobotId(robot_id=self.robot_id, round=start.round, step=step))
            outcome = self._await_outcome(step, start.round)
            s2 = self.seen.state(outcome.world_version, outcome.box)
            if self.arbitrator is not None:
                self.arbitrator.observe(outcome.box, self.seen.goal)
            lr.learn(s, self._joint_for_learning(outcome.actions), outcome.reward, s2, outcome.reached)
            self.stats.steps += 1
            s, step = s2, step + 1
            ended = outcome.done
        if ended:
            # learned from the last step (a retry of this after the next round began is ignored)
            self.env.call("set_robot_ready", RobotId(robot_id=self.robot_id, round=start.round))
            self._await_round(start.round)
        self.stats.rounds += 1

    def _rejoin(self, env_timeout: float) -> None:
        """Register again: after the env came back (a new env process), or after the env
        dropped this robot from the team (its token was briefly lost)."""
        deadline = time.monotonic() + env_timeout
        while not self._env_up.wait(0.1):  # in slices: a stop must not wait for the env
            if self._stop.is_set():
                raise Stopped
            if time.monotonic() > deadline:
                raise TimeoutError(f"robot {self.robot_id}: the env did not come back within {env_timeout:.0f} s")
        self._early.clear()
        while True:  # what the old env (or the old team) sent is void now
            try:
                if isinstance(self._inbox.get_nowait(), StopRequested):
                    raise Stopped
            except queue.Empty:
                break
        self.team.reset()
        self.register()  # idempotent: the env may still hold this robot's registration
        self.stats.rejoins += 1
        self.wait_for_team(env_timeout)

    def run(self, rounds: int, env_timeout: float = 60.0,
            after_round: Callable[[AgentStats], None] | None = None) -> AgentStats:
        """Play ``rounds`` rounds. A lost env or a lost place in the team costs the round in
        progress, not the run: the robot registers again and plays on. ``after_round`` is
        called after each round played (e.g. to checkpoint the tables)."""
        try:
            while self.stats.rounds < rounds and not self._stop.is_set():
                try:
                    self.play_round()
                    if after_round is not None:
                        after_round(self.stats)
                except EnvLost:
                    self._rejoin(env_timeout)
                except RemoteError as exc:
                    if self._stop.is_set():  # a call cut short by the stop is no failure
                        raise Stopped from None
                    lost = exc.kind in (ErrorKind.NOT_MEMBER, ErrorKind.UNKNOWN_ROBOT) or (isinstance(exc, Unreachable)
                                                                           and exc.method in _ENV_METHODS
                                                                           and self._env_down_soon())
                    if not lost:
                        raise
                    self._rejoin(env_timeout)
        except Stopped:  # during a round or a rejoin: what was learned so far is kept
            pass
        return self.stats

    def _env_down_soon(self, grace: float = 2.0) -> bool:
        """An env call found nobody: is the env really gone? (Its token's deletion may lag the call.)"""
        for _ in range(int(grace / 0.05)):
            if not self._env_up.is_set():
                return True
            time.sleep(0.05)
        return not self._env_up.is_set()


_ENV_METHODS = frozenset(m.name for m in ENV_INTERFACE.methods)


class _StepPassed(Exception):
    """The step this robot waited in was applied without it (it was out of the team)."""
