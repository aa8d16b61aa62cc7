"""The group behaviours of coordinated object transportation (Fig 2.9) and their FSA
(Fig 2.10), as data.

Assume Formation = {Find Object = {Search Color Blobs, Laser Measurement}, Move to a
Location ⇄ Obstacle Avoidance}; then Signal (wait until every robot is in formation) and
Carry. A collision during Carry cancels it, reports to the learning/planning unit and
re-plans the formation (back to Move to a Location: the object is known). In the
learning loop each push is one Carry; when it is over the next action's site is the new
formation.
"""

from __future__ import annotations

from robot_model.behaviours.fsa import Fsa, Transition

__all__ = ["TRANSPORT_FSA", "SEARCH", "MEASURE", "MOVE", "AVOID", "SIGNAL", "CARRY", "DONE"]

SEARCH = "assume_formation/find_object/search_color_blobs"
MEASURE = "assume_formation/find_object/laser_measurement"
MOVE = "assume_formation/move_to_location"
AVOID = "assume_formation/obstacle_avoidance"
SIGNAL = "signal"
CARRY = "carry"
DONE = "done"

TRANSPORT_FSA = Fsa(
    name="coordinated transport (Fig 2.10)",
    states=(SEARCH, MEASURE, MOVE, AVOID, SIGNAL, CARRY, DONE),
    initial=SEARCH,
    finals=(DONE,),
    transitions=(
        Transition(SEARCH, "blobs_seen", MEASURE),
        Transition(MEASURE, "object_lost", SEARCH),
        Transition(MEASURE, "object_located", MOVE),
        Transition(MOVE, "obstacle_near", AVOID),
        Transition(AVOID, "path_clear", MOVE),
        Transition(MOVE, "at_location", SIGNAL),
        Transition(SIGNAL, "all_in_formation", CARRY),
        Transition(CARRY, "collision", MOVE, output="report_collision"),
        Transition(CARRY, "push_done", MOVE, output="next_action"),
        Transition(CARRY, "goal_reached", DONE),
    ),
)
