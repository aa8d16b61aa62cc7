"""The action list's passage through one robot (thesis §4.2.1, Fig 4.2): which list a robot
chooses against when lists arrive late, twice or out of order (§1.2's unreliable channel)."""

from __future__ import annotations

from typing import Any, Generator

from protocol.models import ActionList
from robot_agent.inbox import ListArrived
from robot_agent.sequence import ActionSequence
from robot_agent.team_order import TeamOrder


class _Unused:
    def __getattr__(self, name: str) -> Any:
        raise AssertionError(f"{name} was not expected to be used")


def _sequence_fed(arrivals: list[ActionList]) -> ActionSequence:
    """Robot 1 of 3, whose inbox hands it ``arrivals`` one at a time."""
    pending = list(arrivals)
    sequence: ActionSequence

    def next_event(hot: object = None) -> Generator[None, None, ListArrived]:
        if not pending:
            raise AssertionError("the robot waited for a list after every list had arrived")
        arrived = pending.pop(0)
        sequence.keep(arrived)
        return ListArrived(arrived)
        yield  # a generator, as the robot's own: the list is there, so it never sleeps

    sequence = ActionSequence(1, 3, _Unused(), TeamOrder(1, 3), lambda to, fields: None, _Unused(), next_event,
                              _Unused())
    return sequence


def _done(steps: Generator[Any, Any, Any]) -> Any:
    """What a part of the step protocol returns, run to its end (it never sleeps here)."""
    try:
        next(steps)
    except StopIteration as end:
        return end.value
    raise AssertionError("the sequence slept")


def test_a_list_delayed_past_its_rounds_end_is_not_taken_for_the_next_rounds_step_of_that_number():
    """§4.2.1: robot 1 chooses against robot 0's action of this step. A list of round 4's step 5
    that arrives in round 5 names an action robot 0 did not take now; choosing against it could
    repeat robot 0's action, which SQKF excludes."""
    late = ActionList(actions=(2,), is_initial_action=True, step=5, round=4)
    current = ActionList(actions=(0,), is_initial_action=True, step=5, round=5)
    assert _done(_sequence_fed([late, current])._await_list(5, 5)) == current


def test_a_list_of_the_next_round_is_kept_for_it_and_not_taken_now():
    """A list of round 6 that overtakes the end of round 5 is no list of round 5's step."""
    early = ActionList(actions=(4,), is_initial_action=True, step=5, round=6)
    current = ActionList(actions=(1,), is_initial_action=True, step=5, round=5)
    sequence = _sequence_fed([early, current])
    assert _done(sequence._await_list(5, 5)) == current
    assert _done(sequence._await_list(5, 6)) == early


def test_a_list_that_does_not_state_its_round_is_taken_by_its_step_alone():
    """A sender that states no round (−1, as the thesis's receiveRobotActionList) is matched by step."""
    unstated = ActionList(actions=(3,), is_initial_action=True, step=5)
    assert _done(_sequence_fed([unstated])._await_list(5, 9)) == unstated
