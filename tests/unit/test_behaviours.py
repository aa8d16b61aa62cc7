"""The behaviour layer (thesis §2.6): SR behaviours with gains (eq 2.6–2.8), competitive
and cooperative composites (eq 2.9, Fig 2.7/2.8), the lifecycle, and the transport FSA
of Fig 2.9/2.10 as data."""

from __future__ import annotations

import pytest

from robot_model.behaviours.composite import Competitive, Cooperative
from robot_model.behaviours.core import Behaviour, Response, SRBehaviour, Status, Stimulus
from robot_model.behaviours.fsa import Fsa, FsaRun, Transition
from robot_model.behaviours.transport import (AVOID, CARRY, DONE, MEASURE, MOVE, SEARCH, SIGNAL,
                                                          TRANSPORT_FSA)


def toward_goal(s: Stimulus) -> Response:
    return Response(s.direction[0], s.direction[1], 0.0)


def away(s: Stimulus) -> Response:
    return Response(-s.direction[0] * s.strength, -s.direction[1] * s.strength, 0.0)


MOVE_B = SRBehaviour("move_to_goal", "goal", toward_goal, gain=2.0)
AVOID_B = SRBehaviour("avoid", "obstacle", away, threshold=0.3, gain=1.5)


def test_a_behaviour_responds_with_gain_times_mapping_above_threshold_only():
    """eq 2.8: r′ = g·β(s), and no response while λ ≤ τ."""
    assert AVOID_B.respond({"obstacle": Stimulus("obstacle", 0.2, (1.0, 0.0))}) is None
    r = AVOID_B.respond({"obstacle": Stimulus("obstacle", 0.8, (1.0, 0.0))})
    assert r == Response(-1.5 * 0.8, -0.0, 0.0)


def test_competitive_operator_lets_only_the_highest_priority_active_behaviour_through():
    """Fig 2.7, subsumption: obstacle avoidance pre-empts moving to the goal when it fires."""
    c = Competitive("navigate", [AVOID_B, MOVE_B])
    calm = {"goal": Stimulus("goal", 1.0, (0.0, 1.0)), "obstacle": Stimulus("obstacle", 0.1, (1.0, 0.0))}
    assert c.respond(calm) == Response(0.0, 2.0, 0.0) and c.winner == "move_to_goal"
    danger = {**calm, "obstacle": Stimulus("obstacle", 0.9, (1.0, 0.0))}
    assert c.respond(danger) == Response(-1.5 * 0.9, -0.0, 0.0) and c.winner == "avoid"


def test_cooperative_operator_sums_the_gain_scaled_responses():
    """Fig 2.8 / eq 2.9 with vector addition, composite gains G on top of the behaviours' own."""
    c = Cooperative("navigate", [MOVE_B, AVOID_B], gains=[1.0, 2.0])
    s = {"goal": Stimulus("goal", 1.0, (0.0, 1.0)), "obstacle": Stimulus("obstacle", 0.5, (1.0, 0.0))}
    assert c.respond(s) == Response(2.0 * -1.5 * 0.5, 2.0 * 1.0, 0.0)


def test_composites_nest_and_refuse_bad_gains():
    inner = Cooperative("inner", [MOVE_B])
    outer = Competitive("outer", [AVOID_B, inner])
    assert outer.respond({"goal": Stimulus("goal", 1.0, (1.0, 0.0))}) == Response(2.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="one gain"):
        Cooperative("bad", [MOVE_B], gains=[-1.0])


class Countdown(Behaviour):
    def __init__(self, n: int) -> None:
        super().__init__("countdown")
        self.n, self.left, self.events = n, 0, []

    def initialise(self) -> None:
        self.left = self.n
        self.events.append("initialise")

    def update(self) -> Status:
        self.left -= 1
        return Status.RUNNING if self.left > 0 else Status.SUCCESS

    def terminate(self, new_status: Status) -> None:
        self.events.append(f"terminate:{new_status.value}")


def test_lifecycle_initialises_on_activation_and_terminates_when_done():
    """py_trees' contract: initialise when not RUNNING, terminate when the result is final."""
    b = Countdown(3)
    assert [b.tick() for _ in range(4)] == [Status.RUNNING, Status.RUNNING, Status.SUCCESS, Status.RUNNING]
    assert b.events == ["initialise", "terminate:success", "initialise"]
    b.stop()
    assert b.status == Status.INVALID and b.events[-1] == "terminate:invalid"


class SetUpOnce(Countdown):
    def setup(self) -> None:
        self.events.append("setup")


def test_setup_runs_once_before_the_first_tick_and_never_again():
    """py_trees' lifecycle split (docs/architecture.md §9): hardware checks in ``setup``, once, before the first
    ``initialise``; re-activation initialises again but does not set up again."""
    b = SetUpOnce(1)
    assert b.events == []  # not in __init__
    b.tick()
    b.tick()
    assert b.events == ["setup", "initialise", "terminate:success", "initialise", "terminate:success"]


def test_transport_fsa_walks_its_states_in_the_order_of_fig_2_10():
    run = FsaRun(TRANSPORT_FSA)
    run.feed_all(["blobs_seen", "object_located", "obstacle_near", "path_clear", "at_location", "all_in_formation",
                  "goal_reached"])
    assert run.visited == [SEARCH, MEASURE, MOVE, AVOID, MOVE, SIGNAL, CARRY, DONE] and run.done


def test_a_collision_during_carry_cancels_it_reports_and_replans_the_formation():
    """§2.6.5: cancel Carry, report to the learning/planning unit, re-plan the formation."""
    run = FsaRun(TRANSPORT_FSA)
    run.feed_all(["blobs_seen", "object_located", "at_location", "all_in_formation", "collision"])
    assert run.state == MOVE and run.outputs == ["report_collision"]


def test_inputs_that_do_not_concern_the_state_leave_it_and_unknown_inputs_are_refused():
    run = FsaRun(TRANSPORT_FSA)
    assert run.feed("collision") == SEARCH  # nothing to cancel while searching
    with pytest.raises(ValueError, match="unknown input 'teleport'"):
        run.feed("teleport")


def test_fsa_is_printable_and_shows_the_hierarchy():
    text = TRANSPORT_FSA.describe()
    assert "q0 = assume_formation/find_object/search_color_blobs" in text
    assert "      search_color_blobs (initial)" in text and "carry --collision--> assume_formation/move_to_location" \
        in text
    assert TRANSPORT_FSA.path(MEASURE) == ("assume_formation", "assume_formation/find_object", MEASURE)
    assert TRANSPORT_FSA.to_dot().startswith('digraph "coordinated transport (Fig 2.10)"')


@pytest.mark.parametrize("transitions, message", [
    ((Transition("a", "x", "zz"),), "unknown state 'zz'"),
    ((Transition("a", "x", "b"), Transition("a", "x", "a")), "δ must be a function"),
    ((Transition("b", "x", "a"),), "final state 'b' has an outgoing transition"),
])
def test_fsa_declarations_are_checked(transitions, message):
    with pytest.raises(ValueError, match=message):
        Fsa("t", ("a", "b"), "a", ("b",), transitions)


def test_signal_succeeds_only_once_every_robot_of_the_team_has_signalled():
    """Fig 2.9's Signal (a communication behaviour): RUNNING until the whole formation is in place."""
    from robot_model.behaviours.signal import Signal, TeamBoard

    board, team = TeamBoard(), frozenset({0, 1, 2})
    s0, s1, s2 = (Signal(i, team, board) for i in range(3))
    assert s0.tick() == Status.RUNNING and s1.tick() == Status.RUNNING
    assert s2.tick() == Status.SUCCESS
    assert s0.tick() == Status.SUCCESS and board.signalled() == team
    with pytest.raises(ValueError, match="not in the team"):
        Signal(7, team, board)
