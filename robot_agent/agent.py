"""A robot agent: the thesis's ``robot`` thread with its ``robotServer`` (Appendix,
robotServerInterface), running the step protocol of docs/architecture.md §5 against the env.

The agent sleeps in `become_waiting(timeout)` until a peer hands it the action list
(sequential SQKF) or the env's step event wakes it after a box response; the event also
carries what it learns from. It never waits forever: on a timeout it asks the env where
the round stands (`get_round_state`) and, once the step was applied, asks for the step's
event again (`get_step_event`), so a lost wake-up costs one timeout, not the run, and the
robot learns exactly what the env's log records. A link that drops is ridden out
(`robot_agent.membership`): the robot waits for the env, keeps its tables, and rejoins.

The robot has one owner (docs/architecture.md §6): its messages, calls, timers and the step
protocol itself all run under its executor, one piece at a time, so its learner, pose and
counters need no lock. The protocol is a generator that yields where the robot sleeps; a step
goes on where its step event or list lands (`robot_agent.driver`), and whatever makes a call
goes on on the robot thread, which spins the executor.

Its concerns live beside it: the inbox (`robot_agent.inbox`), the action list's passage
(`robot_agent.sequence`), registration and recovery (`robot_agent.membership`) and the
observation cache (`robot_agent.surroundings`).
"""

from __future__ import annotations

import logging
import threading
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Literal, get_args

from protocol.codec import DecodeError, decode, decode_either, pack
from protocol.interfaces import ENV_INTERFACE
from protocol.keys import Keys
from protocol.models import (ABSENT, EMPTY, ActionList, BoolReply, Empty, ErrorKind, Pose, PoseReply, RobotId,
                             RobotState, RobotStatus, RoundEvent, RoundState, SetRobotAction, SetRobotStatus,
                             StepEvent, StepQuery, StepReport, WorldEvent)
from transport.base import Transport
from transport.executor import Executor
from transport.rpc import RemoteError, RobotClient
from transport.wire_faults import WireFaults
from robot_agent.bodies import Body, SimBody
from robot_agent.driver import ProtocolDriver, Steps, Wait
from robot_agent.inbox import (STOP_REQUESTED, WAKE_UP, EnvGone, Inbox, InboxEvent, ListArrived,
                               StepArrived, Stopped, StopRequested, TeammateStatus, WakeUp)
from learning.learners import Learner
from learning.learners.joint import learned_joint
from robot_agent.membership import EnvLost, LinkLost, Membership, PatientEnvClient
from robot_agent.surroundings import Surroundings
from learning.planning.arbitrator import PlanArbitrator
from robot_agent.sequence import ActionSequence, ListFields, StepPassed, fill_absent
from robot_agent.team_order import TeamOrder

if TYPE_CHECKING:
    from learning.planning.box_planner import BoxPlanner

__all__ = ["RobotAgent", "RobotServer", "AgentStats", "EnvLost", "Stopped", "fill_absent", "StepMessages",
           "STEP_MESSAGES"]

log = logging.getLogger(__name__)

StepMessages = Literal["publish", "rpc"]
STEP_MESSAGES: tuple[str, ...] = get_args(StepMessages)
_NOT_FOR_ROBOTS = (RoundEvent.__name__, WorldEvent.__name__)  # the env's events a robot does not act on


@dataclass(frozen=True)
class StepOutcome:
    """What a robot learns from after a box response (from the step event, or read back)."""

    actions: tuple[int, ...]
    reward: float
    box: tuple[float, float, float]
    reached: bool
    done: bool
    world_version: int

    @classmethod
    def of(cls, ev: StepEvent) -> "StepOutcome":
        return cls(ev.actions, ev.reward, (ev.box.x, ev.box.y, ev.box.theta), ev.reached, ev.done, ev.world_version)


@dataclass
class AgentStats:
    rounds: int = 0  # rounds this robot learned in: a round counts once, however often the link dropped in it
    steps: int = 0
    lost_wakeups: int = 0
    rejoins: int = 0  # re-registrations after the env came back or after being dropped from the team


class _RunGone(EnvLost):
    """The env run this robot played a step with is gone; ``outcome``: that step's, if the env
    there now holds it (it went on from the old run's log)."""

    def __init__(self, outcome: StepOutcome | None) -> None:
        super().__init__()
        self.outcome = outcome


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
                 arbitrator: "PlanArbitrator | None" = None, planner: "BoxPlanner | None" = None,
                 body: Body | None = None, step_messages: StepMessages = "publish",
                 executor: Executor | None = None, link_grace: float = 60.0) -> None:
        """``arbitrator``: §2.5's switch between learning and the leader's planning (sequential
        protocol only); ``planner``: given to the leader (robot 0), who plans for the team.
        ``step_messages``: how the step-critical messages go (the action list to the next
        robot, this robot's action and readiness to the env): ``publish``, one-way, with the
        step event as the acknowledgement; or ``rpc``, as calls that wait for their replies.
        ``executor``: where the robot's handlers run; the robot thread spins it (one of its own
        unless given). ``link_grace``: how long the robot waits for an env that stopped
        answering before it gives up (`LinkLost`)."""
        if arbitrator is not None and not learner.sequential:
            raise ValueError("arbitrator: the learning/planning switch runs on the sequential (SQKF) protocol")
        if step_messages not in STEP_MESSAGES:
            raise ValueError(f"step_messages: {step_messages!r} is not one of {', '.join(STEP_MESSAGES)}")
        self.step_messages = step_messages
        self.transport, self.keys = transport, keys
        self.robot_id = robot_id
        self.learner = learner
        self.n_robots = n_robots
        self.force = force
        self.wait_timeout = wait_timeout
        self._stands = (0.0, 0.0, 0.0)  # where the body says it stands: a Pose only when somebody asks
        scoped = {m.name for m in ENV_INTERFACE.methods if m.robot_scoped}  # called on this robot's own key
        self.env = PatientEnvClient(transport, lambda m: keys.env_robot_rpc(m, robot_id) if m in scoped
                                    else keys.env_rpc(m), timeout=rpc_timeout, retries=rpc_retries)
        self._peers = {j: RobotClient(transport, (lambda m, j=j: keys.robot_rpc(j, m)), timeout=rpc_timeout,
                                      retries=rpc_retries) for j in range(robot_id + 1, n_robots)}
        self.executor = executor or Executor(f"robot-{robot_id}", where_it_lands=True)
        self._inbox = Inbox()
        self._stop = threading.Event()
        self.undecodable = WireFaults(log)
        self.team = TeamOrder(robot_id, n_robots)  # the team of the current step, in sequence order
        self._report_key = keys.step_report(robot_id)
        self._list_keys = {j: keys.action_list(j) for j in range(robot_id + 1, n_robots)}
        self.stats = AgentStats()
        self._learned: set[tuple[str, int]] = set()  # (env run, round) of the rounds this robot learned in
        self._round_key: tuple[str, int] | None = None  # the round the learner last started
        # (env run, round, step) of a step this robot pushed in and never heard back about: it gave
        # up on the env while it waited (its tables lack that step, which the env's log may hold)
        self.unheard: list[tuple[str, int, int]] = []
        self.seen = Surroundings(self.env)  # box, goal and obstacles as of the last step
        self.membership = Membership(robot_id, n_robots, self.env, keys, force, self._inbox, self._stop, self.executor,
                                     link_grace)
        self.env.on_silence = self.membership.ride_out
        self.arbitrator, self.planner = arbitrator, planner
        self.last_action = -1
        self.round = -1
        self.step = -1
        self.body: Body = body if body is not None else SimBody()  # what carries out the pushes
        self.sequence = ActionSequence(robot_id, n_robots, learner, self.team, self._send_list, self._round_state,
                                       self._next_event, self.seen, arbitrator, planner)
        self._events = transport.subscribe(keys.env_events, self._on_event, self.executor)
        self._lists = transport.subscribe(keys.action_list(robot_id), self._on_list, self.executor)

    # -- the robot thread's own methods (thesis: becomeWaiting, awakeMe, amSleeping, modiRobotActionList)
    def become_waiting(self, timeout: float, hot: Callable[[InboxEvent], bool] | None = None
                       ) -> Steps[InboxEvent | None]:
        """Sleep until woken or ``timeout`` seconds pass (None); ``hot``: the events the step may
        go on from where they land (`robot_agent.driver`)."""
        event = self._inbox.take()
        if event is None:
            event = yield Wait(timeout, hot)
        return event

    def awake_me(self) -> bool:
        was = self._inbox.sleeping
        self._inbox.put(WAKE_UP)
        return was

    def am_sleeping(self) -> bool:
        return self._inbox.sleeping

    def modi_robot_action_list(self, action_list: ActionList) -> None:
        self._inbox.put(ListArrived(action_list))

    @property
    def pose(self) -> Pose:
        """Where the robot stands (robotServerInterface ``getRobotPose``, its broadcast state),
        made when read: a few times a second, not at every step."""
        x, y, theta = self._stands
        return Pose(x=x, y=y, theta=theta)

    @property
    def stopping(self) -> bool:
        return self._stop.is_set()

    def stop(self) -> None:
        """From any thread (a signal, a lost serial link): the robot thread ends its run."""
        self._stop.set()
        self.executor.post(self._inbox.put, STOP_REQUESTED)

    def close(self) -> None:
        self.stop()
        self._events.close()
        self._lists.close()

    @property
    def planned_steps(self) -> int:
        """Steps this robot took its place in the leader's plan (§2.5)."""
        return self.sequence.planned_steps

    def state(self) -> RobotState:
        """What this robot publishes for observers (docs/architecture.md §5 ``robot/<id>/state``)."""
        clients = [self.env] + list(self._peers.values())
        return RobotState(robot_id=self.robot_id, alive=not self._stop.is_set(), sleeping=self.am_sleeping(),
                          pose=self.pose, last_action=self.last_action, force=self.force, round=self.round,
                          step=self.step, retries=sum(c.retried for c in clients),
                          timeouts=sum(c.unreachable for c in clients), lost_wakeups=self.stats.lost_wakeups,
                          rejoins=self.stats.rejoins)

    def _on_event(self, key: str, payload: bytes) -> None:
        """A step event wakes this robot (the env's awakeAllRobots after a box response); a
        teammate's status change wakes it too, so a waiting robot re-forms the sequence. The
        env's other events (the world, a round's end) it needs not."""
        try:
            event = decode_either(payload, StepEvent, RobotStatus, ignore=_NOT_FOR_ROBOTS)
        except DecodeError as exc:  # a lost wake-up is recovered by get_round_state, but it is said
            self.undecodable(key, exc)
            return
        if isinstance(event, StepEvent):
            self._inbox.put(StepArrived(event))
        elif event is not None:
            self._inbox.put(TeammateStatus(event))  # type: ignore[arg-type]

    def _on_list(self, key: str, payload: bytes) -> None:
        """The action list as a publication: what ``receive_robot_action_list`` does, one-way."""
        try:
            action_list = decode(payload, ActionList)
        except DecodeError as exc:  # the sequence recovers the step's list from the env after a wait
            self.undecodable(key, exc)
            return
        self.modi_robot_action_list(action_list)

    def _send_list(self, to: int, handed: ListFields) -> None:
        if self.step_messages == "publish":
            self.transport.publish(self._list_keys[to], pack(ActionList, handed._asdict()))
            return
        try:
            self._peers[to].receive_robot_action_list(ActionList(**handed._asdict()))
        except RemoteError:
            pass  # unreachable: its successor rebuilds the list from the env after a wait

    def _report(self, action: int, round_index: int, step: int, *, as_calls: bool = False) -> None:
        """This robot's action and readiness for ``step``, to the env: one publication, or the
        two calls (in ``rpc`` mode, and to recover a report that got no step event)."""
        if self.step_messages == "publish" and not as_calls:
            self.transport.publish(self._report_key, pack(StepReport, {  # our own numbers: the env validates them
                "robot_id": self.robot_id, "action": action, "round": round_index, "step": step}))
            return
        self.env.set_robot_action(SetRobotAction(robot_id=self.robot_id, action=action, round=round_index, step=step))
        self.env.set_robot_ready(RobotId(robot_id=self.robot_id, round=round_index, step=step))

    def register(self) -> int:
        """Join the team at the env, and read the detection radius the world is played with."""
        with self.executor.owned():
            robot_id = self.membership.register()
            self.seen.read_radius()
        return robot_id

    def _round_state(self) -> RoundState:
        return self.env.get_round_state()

    # -- waiting ---------------------------------------------------------------------
    def _next_event(self, hot: Callable[[InboxEvent], bool] | None = None) -> Steps[InboxEvent | None]:
        """The next inbox event, with action lists set aside for the sequence; None on a timeout."""
        if self._stop.is_set():
            raise Stopped
        event = yield from self.become_waiting(self.wait_timeout, hot)
        if event is None:
            self.stats.lost_wakeups += 1
            return None
        if isinstance(event, StopRequested):
            raise Stopped
        if isinstance(event, EnvGone):
            raise EnvLost
        if isinstance(event, ListArrived):
            self.sequence.keep(event.actions)
        elif isinstance(event, StepArrived):
            self.team.update(event.event.members)
        elif isinstance(event, TeammateStatus) and not event.status.alive:
            self.team.drop(event.status.robot_id)
        return event

    def _outcome_hot(self, step: int, round_index: int) -> Callable[[InboxEvent], bool]:
        """The events `_await_outcome` may go on from where they land: a list or a teammate's
        status it keeps, an event of another step it skips, and the step's own when what follows
        it is the next step's choice: the round goes on, the world is the one this robot read,
        and the robot was in the step and stays in the team."""
        robot_id, n_robots, seen = self.robot_id, self.n_robots, self.seen

        def hot(event: InboxEvent) -> bool:
            if isinstance(event, (ListArrived, TeammateStatus)):
                return True
            if not isinstance(event, StepArrived):
                return False
            ev = event.event
            if ev.step != step or ev.round != round_index:
                return True
            return (not ev.done and ev.world_version == seen.version and robot_id in ev.members
                    and not (len(ev.actions) == n_robots and ev.actions[robot_id] == ABSENT))

        return hot

    def _await_outcome(self, step: int, round_index: int) -> Steps[StepOutcome]:
        """Sleep until the box response of ``step``: its event, or, after a lost wake-up, the
        event asked for again once the round state says the step was applied. `StepPassed` if
        it was applied without this robot; `EnvLost` if the env it played with is gone."""
        hot = self._outcome_hot(step, round_index)
        while True:
            event = yield from self._next_event(hot)
            if isinstance(event, StepArrived):
                ev = event.event
                if ev.step == step and ev.round == round_index:
                    return self._outcome_of(ev)
                continue  # a stale event of an earlier step
            if isinstance(event, (ListArrived, TeammateStatus)):
                continue
            state = self._round_state()
            run = self.membership.env_run
            if state.env_run != run or state.round != round_index or state.step > step:
                outcome = self._asked_again(round_index, step, run)
                if state.env_run != run:  # learned, or not: either way, register with the env there is now
                    raise _RunGone(outcome)
                if outcome is None:
                    raise StepPassed
                return outcome
            if event is None and self.step_messages == "publish":  # the report may be lost: say it again
                self._report(self.last_action, round_index, step, as_calls=True)

    def _outcome_of(self, ev: StepEvent) -> StepOutcome:
        if len(ev.actions) == self.n_robots and ev.actions[self.robot_id] == ABSENT:
            raise StepPassed  # applied without this robot (the env had let it go)
        return StepOutcome.of(ev)

    def _asked_again(self, round_index: int, step: int, run: str) -> StepOutcome | None:
        """The event of a step this robot reported for, from the env (None: the env never applied
        it, or applied it without this robot): what the env's log holds, nothing else."""
        try:
            ev = self.env.get_step_event(StepQuery(round=round_index, step=step, env_run=run))
        except RemoteError as exc:
            if exc.kind == ErrorKind.NOT_HELD:
                return None
            raise
        try:
            return self._outcome_of(ev)
        except StepPassed:
            return None

    def _await_round(self, round_index: int) -> Steps[None]:
        """Sleep until the env has started the round after ``round_index`` (it wakes every robot)."""
        while self._round_state().round == round_index:
            yield from self._next_event()

    def _await_membership(self, round_index: int) -> Steps[StepEvent | None]:
        """A robot out of the team waits for the step event that takes it in; None when the
        round ended first, or when a wake-up or timeout says to read the round state again."""
        while True:
            event = yield from self._next_event()
            if isinstance(event, StepArrived):
                ev = event.event
                if ev.round == round_index and (ev.done or self.robot_id in ev.members):
                    return None if ev.done else ev
            elif event is None or isinstance(event, WakeUp):
                return None

    def _catch_up(self, round_index: int) -> Steps[tuple[int, int] | None]:
        """Where this robot plays on in round ``round_index`` after it lost its step (it was out
        of the team, or the step was applied without it): its state and step, once it is in the
        team; None when the round is over for it."""
        while True:
            state = self._round_state()
            if state.round != round_index or state.done:
                return None
            self.team.update(state.members)
            if self.robot_id in self.team:
                return self.seen.state(state.world_version), state.step
            joined = yield from self._await_membership(round_index)
            if joined is not None:
                self.team.update(joined.members)
                box = (joined.box.x, joined.box.y, joined.box.theta)
                return self.seen.state(joined.world_version, box), joined.step + 1

    # -- the step protocol -------------------------------------------------------------
    def _took(self, action: int, round_index: int, step: int) -> None:
        """Carry the push out (a real body drives there and pushes) and stand where the body says."""
        self._stands = self.body.carry_out(action, self.seen.box)
        self.last_action, self.round, self.step = action, round_index, step

    def _start_round(self, key: tuple[str, int]) -> None:
        """A round begins for this robot: its learner's per-round schedule restarts once per round
        (not again when it comes back to the same round after a dropped link, as a replay of
        the env's log has it), the planning parts at every (re)entry."""
        if key != self._round_key:
            self.learner.start_round()
            self._round_key = key
        for part in (self.arbitrator, self.planner):
            if part is not None:
                part.start_round()

    def _play_step(self, s: int, step: int, round_index: int) -> Steps[tuple[int, StepOutcome]]:
        """Choose, push, report to the env, wait for the box response, learn: docs/architecture.md §5.
        If the env goes while this robot waits, the step's event is asked for once it is back."""
        action = yield from self.sequence.choose(step, round_index, s)
        self._took(action, round_index, step)
        self._report(action, round_index, step)
        run = self.membership.env_run
        try:
            try:
                outcome = yield from self._await_outcome(step, round_index)
            except EnvLost as lost:
                if isinstance(lost, _RunGone):  # already asked of the env there is now
                    recovered = lost.outcome
                else:  # its token went while this robot slept: ask the env that comes back
                    self.membership.await_env()
                    recovered = self._asked_again(round_index, step, run)
                if recovered is not None:
                    self._learn(s, recovered, run, round_index)
                raise
        except LinkLost:
            self.unheard.append((run, round_index, step))
            raise
        return self._learn(s, outcome, run, round_index), outcome

    def _learn(self, s: int, outcome: StepOutcome, run: str, round_index: int) -> int:
        """Learn the step from the env's record of it (`learned_joint`); the round counts as played."""
        s2 = self.seen.state(outcome.world_version, outcome.box)
        if self.arbitrator is not None:
            self.arbitrator.observe(outcome.box, self.seen.goal)
        self.learner.learn(s, learned_joint(outcome.actions, self.learner.sequential), outcome.reward, s2,
                           outcome.reached)
        self.stats.steps += 1
        self._learned.add((run, round_index))
        self.stats.rounds = len(self._learned)
        return s2

    def play_round(self, rounds: int) -> Steps[bool]:
        """One round of the step protocol; returns after the next round has started, or, if it
        is the last of this robot's ``rounds``, once it has left the team (nobody then waits for
        it). True if this robot learned in it: a round that ended before it took a step (it
        joined at the round's end, or was never let in) is no round of its own, and is not
        counted; a round it comes back to after a dropped link is counted once."""
        start = self._round_state()
        key = (self.membership.env_run, start.round)
        self._start_round(key)
        last = len(self._learned) + (key not in self._learned) >= rounds
        self.team.update(start.members)
        at = None if start.done else (
            (self.seen.state(start.world_version), start.step) if self.robot_id in self.team
            else (yield from self._catch_up(start.round)))
        ended = start.done  # the round ended here (not moved on without this robot)
        while at is not None:
            s, step = at
            try:
                s2, outcome = yield from self._play_step(s, step, start.round)
            except StepPassed:
                at = yield from self._catch_up(start.round)
                continue
            if outcome.done:
                ended = True
                break
            at = (s2, step + 1) if self.robot_id in self.team else (yield from self._catch_up(start.round))
        else:
            ended = ended or self._round_state().round == start.round
        played = key in self._learned
        if last and played:
            self.leave()
        elif ended:
            # learned from the last step (a retry of this after the next round began is ignored)
            self.env.set_robot_ready(RobotId(robot_id=self.robot_id, round=start.round))
            yield from self._await_round(start.round)
        return played

    def leave(self) -> None:
        """Leave the team now (§2.8's robot status set to False): the next step forms without
        this robot instead of waiting for it, or for its liveliness token to go."""
        self.env.set_robot_status(SetRobotStatus(robot_id=self.robot_id, status=False))

    # -- the run and its recovery --------------------------------------------------------
    def _rejoin(self, env_timeout: float) -> None:
        """Register again: after the env came back (a new env process, or the same one after a
        dropped link), or after the env dropped this robot from the team (its token was lost)."""
        self.membership.await_env()
        self.sequence.forget()
        self.seen.forget()
        self._inbox.drain()
        self.team.reset()
        self.register()  # idempotent: the env may still hold this robot's registration
        self.stats.rejoins += 1
        self.membership.wait_for_team(env_timeout)

    def run(self, rounds: int, env_timeout: float = 60.0,
            after_round: Callable[[AgentStats], None] | None = None) -> AgentStats:
        """Play ``rounds`` rounds. A lost env or a lost place in the team costs the round in
        progress, not the run: the robot registers again and plays on (a call that meets
        silence waits for the env there, up to the link grace: `LinkLost` after it).
        ``after_round`` is called after each round played (e.g. to checkpoint the tables).
        The calling thread is the robot thread: it spins the robot's executor until the rounds
        are over, while each step goes on where its message lands (`robot_agent.driver`)."""
        self._driver = ProtocolDriver(self.executor, self._inbox, hot=self._steps_where_they_land,
                                      tick=min(0.05, self.wait_timeout / 4))
        return self._driver.run(self._rounds(rounds, env_timeout, after_round))

    @property
    def _steps_where_they_land(self) -> bool:
        """A step goes on where its message lands only if what follows makes no call (the
        ``publish`` step messages) and the body carries a push out at once (not a Pioneer,
        which drives for seconds)."""
        return self.step_messages == "publish" and getattr(self.body, "quick", False)

    def _rounds(self, rounds: int, env_timeout: float,
                after_round: Callable[[AgentStats], None] | None) -> Steps[AgentStats]:
        rejoin = False
        try:
            while self.stats.rounds < rounds and not self._stop.is_set():
                try:
                    if rejoin:
                        self._rejoin(env_timeout)
                        rejoin = False
                    if (yield from self.play_round(rounds)) and after_round is not None:
                        after_round(self.stats)
                except EnvLost:
                    rejoin = True
                except RemoteError as exc:
                    if self._stop.is_set():  # a call cut short by the stop is no failure
                        raise Stopped from None
                    if not self.membership.lost_place(exc):
                        raise
                    rejoin = True
        except Stopped:  # during a round or a rejoin: what was learned so far is kept
            pass
        return self.stats
