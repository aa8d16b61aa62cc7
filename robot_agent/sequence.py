"""One step of the sequential protocol as one robot plays it (thesis §4.2.1, Fig 4.2): wait for
the action list of the robots before it, choose against it, hand the list on; and how the
list is rebuilt from the env when its sender died or it was lost (§2.8)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Callable, NamedTuple

from protocol.models import ABSENT, ActionList, RoundState
from robot_agent.driver import Steps
from robot_agent.inbox import InboxEvent, ListArrived, StepArrived, TeammateStatus
from learning.learners import Learner
from learning.learners.joint import fill_absent
from robot_agent.surroundings import Surroundings
from learning.planning.arbitrator import PLANNING, PlanArbitrator
from robot_agent.team_order import TeamOrder

if TYPE_CHECKING:
    from learning.planning.box_planner import BoxPlanner

__all__ = ["ActionSequence", "StepPassed", "fill_absent"]


class ListFields(NamedTuple):
    """The action list this robot hands on (`ActionList`'s fields): what it received and chose,
    sent as it is; the next robot validates it."""

    actions: tuple[int, ...]
    is_initial_action: bool
    step: int
    planned: bool
    round: int


class StepPassed(Exception):
    """The step this robot waited in was applied without it (it was out of the team)."""


def _a_list(event: InboxEvent) -> bool:
    """What `_await_list` may go on from where it lands: a list (the step's, kept or skipped);
    anything else has it ask the env."""
    return isinstance(event, ListArrived)


def _current(action_list: ActionList, step: int, round_index: int) -> bool:
    """Could ``action_list`` still be this step's or a later one's? (−1: the sender did not say.)"""
    if action_list.round >= 0 and action_list.round != round_index:
        return action_list.round > round_index
    return action_list.step < 0 or action_list.step >= step


class ActionSequence:
    """The action list's passage through one robot: ``choose`` this step's action against the
    actions of the robots before it."""

    def __init__(self, robot_id: int, n_robots: int, learner: Learner, team: TeamOrder,
                 send_list: Callable[[int, ListFields], None], round_state: Callable[[], RoundState],
                 next_event: Callable[[Callable[[InboxEvent], bool] | None], Steps[InboxEvent | None]],
                 seen: Surroundings,
                 arbitrator: PlanArbitrator | None = None, planner: "BoxPlanner | None" = None) -> None:
        self.robot_id, self.n_robots, self.learner, self.team = robot_id, n_robots, learner, team
        self._send_list, self._round_state, self._next_event, self._seen = send_list, round_state, next_event, seen
        self.arbitrator, self.planner = arbitrator, planner
        self._early: list[ActionList] = []  # lists that arrived while waiting for something else
        self.recovered_lists = 0  # lists rebuilt from the env's record (the sender died or the list was lost)
        self.planned_steps = 0

    def keep(self, action_list: ActionList) -> None:
        """A list that came while this robot waited for something else (the next step's list may
        come before this step's event)."""
        self._early.append(action_list)

    def forget(self) -> None:
        """What the old env (or the old team) sent is void."""
        self._early.clear()

    def _list_from_env(self, step: int, round_index: int) -> ActionList | None:
        """After a timeout or a teammate's death: the list rebuilt from the env's record of this
        step, once every member before this robot has set its action; else None (wait on)."""
        state = self._round_state()
        if state.round != round_index or state.step != step or state.done:
            raise StepPassed
        self.team.update(state.members)
        if self.robot_id not in state.members:
            raise StepPassed  # dropped from the team (it thought this robot died): rejoin
        before = [m for m in state.members if m < self.robot_id]
        if any(state.chosen[m] == ABSENT for m in before):
            return None
        self.recovered_lists += 1
        prefix = tuple(state.chosen[j] if j in state.members else ABSENT for j in range(self.robot_id))
        return ActionList(actions=prefix, is_initial_action=not before, step=step, round=round_index)

    def _await_list(self, step: int, round_index: int) -> Steps[ActionList]:
        """The action list of the members before this robot for ``step``. A lost list, or a
        sender that died holding it, costs one wait: then the list is rebuilt from the env (each
        robot sets its action at the env after handing the list on)."""
        while True:
            self._early = [e for e in self._early if _current(e, step, round_index)]  # old lists, duplicated or late
            for i, early in enumerate(self._early):
                if early.step == step and early.round in (-1, round_index):
                    return self._early.pop(i)
            if self.team.predecessor() is None:  # the leader left: this robot now starts the sequence
                return ActionList(actions=(ABSENT,) * self.robot_id, is_initial_action=True, step=step,
                                  round=round_index)
            event = yield from self._next_event(_a_list)
            if event is None or isinstance(event, (TeammateStatus, StepArrived)):
                rebuilt = self._list_from_env(step, round_index)
                if rebuilt is not None:
                    return rebuilt

    def _hand_on(self, actions: tuple[int, ...], step: int, round_index: int, planned: bool) -> None:
        """Give the list to the next member. If it never arrives (the list was lost, or the next
        died and its successor waits), the waiting robot rebuilds it from the env's record after
        a wait, so a dead teammate never blocks the sequence."""
        nxt = self.team.successor()
        if nxt is None:
            return
        if not planned:  # members between this robot and the next left: their slots are absent
            actions = actions + (ABSENT,) * (nxt - len(actions))
        self._send_list(nxt, ListFields(actions, self.team.predecessor() is None, step, planned, round_index))

    def _plan(self, received: ActionList | None) -> tuple[int, ...] | None:
        """The team's planned joint action this step, if planning holds the decision rights."""
        if received is not None:
            return tuple(received.actions) if received.planned else None
        if self.arbitrator is None or self.arbitrator.mode != PLANNING or self.planner is None:
            return None  # only the leader (robot 0) carries a planner; without it the team learns
        # the leader fuses what the team senses: in simulation every robot reads the same obstacle group
        return self.planner.suggest(self._seen.box, self._seen.goal, self._seen.obstacles)

    def choose(self, step: int, round_index: int, s: int) -> Steps[int]:
        """This robot's action for ``step``: its place in the leader's plan, or its learner's
        choice given the actions before it (sequential), or on its own (independent, team)."""
        lr = self.learner
        if not lr.sequential:
            return lr.select(s, ())
        received = (yield from self._await_list(step, round_index)) if self.team.predecessor() is not None else None
        return self._decide(received, step, round_index, s)

    def _decide(self, received: ActionList | None, step: int, round_index: int, s: int) -> int:
        """Choose against ``received`` (None: this robot starts the sequence) and hand the list on."""
        lr = self.learner
        plan = self._plan(received)
        if plan is not None:  # the leader decides for the team (§2.5): take my place in its plan
            action = plan[self.robot_id]
            self.planned_steps += 1
            self._hand_on(tuple(plan), step, round_index, planned=True)
        else:
            prefix = tuple(received.actions[: self.robot_id]) if received is not None else ()
            prefix = prefix + (ABSENT,) * (self.robot_id - len(prefix))  # members before me that left
            seen_as = fill_absent(prefix)
            action = lr.select(s, seen_as)
            self._hand_on((*prefix, action), step, round_index, planned=False)
        return action
