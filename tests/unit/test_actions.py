"""The push-action table of Fig 3.16 (docs/architecture.md §3) and its box-frame geometry."""

from __future__ import annotations

import math

import pytest

from protocol.actions import ACTIONS, action_by_name, box_to_world, contact_point_world, push_direction_world, world_to_box


def test_table_matches_fig_3_16():
    """a1 (−60, 0) → +x; a2 (+60, 0) → −x; a3/a4 bottom corners → +y; a5/a6 top corners → −y."""
    table = {a.name: (a.contact, a.direction) for a in ACTIONS}
    assert table == {
        "a1": ((-60.0, 0.0), (1.0, 0.0)), "a2": ((60.0, 0.0), (-1.0, 0.0)),
        "a3": ((-30.0, -40.0), (0.0, 1.0)), "a4": ((30.0, -40.0), (0.0, 1.0)),
        "a5": ((-30.0, 40.0), (0.0, -1.0)), "a6": ((30.0, 40.0), (0.0, -1.0)),
    }


def test_every_push_points_into_the_box():
    """A push acts on the box edge and is directed inward (contact · direction < 0)."""
    for a in ACTIONS:
        assert a.contact[0] * a.direction[0] + a.contact[1] * a.direction[1] < 0


def test_contact_point_of_a_turned_box():
    """With the box at (100, 50) turned 90°, a1's contact (−60, 0) lies at (100, −10)."""
    assert contact_point_world((100.0, 50.0, math.pi / 2), 0) == pytest.approx((100.0, -10.0))


def test_push_direction_of_a_turned_box():
    """With the box turned 90°, a3 (pushing box +y) pushes along world −x."""
    assert push_direction_world((0.0, 0.0, math.pi / 2), 2) == pytest.approx((-1.0, 0.0))


def test_box_frame_round_trip():
    pose = (12.0, -7.0, 0.7)
    assert world_to_box(pose, box_to_world(pose, (3.0, 4.0))) == pytest.approx((3.0, 4.0))


def test_unknown_action_name_is_refused():
    with pytest.raises(KeyError, match="a7"):
        action_by_name("a7")
