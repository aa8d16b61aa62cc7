"""The 13-bit state code of thesis §3.4.3.1 (Fig 3.14/3.15, eq 3.11), checked bit by bit
against layouts worked out by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from world.perception import decode_state, state_of

BOX = (400.0, 300.0, 0.0)
R = 72.0


def at_bearing(deg: float, dist: float = 60.0, pose=BOX) -> tuple[float, float]:
    a = pose[2] + math.radians(deg)
    return pose[0] + dist * math.cos(a), pose[1] + dist * math.sin(a)


def test_goal_straight_ahead_is_state_zero():
    """eq 3.11: θ = 0° → INT(0 / 11.25) = 0, and no obstacle bits."""
    assert state_of(BOX, (600.0, 300.0), np.zeros((0, 3)), R) == 0


@pytest.mark.parametrize("deg, expected", [(90.0, 8), (180.0, 16), (270.0, 24), (11.3, 1), (11.2, 0), (359.0, 31)])
def test_goal_bits_are_int_of_theta_over_11_25(deg: float, expected: int):
    """eq 3.11 on hand-computed bins: 90/11.25 = 8, 359/11.25 = 31.9 → 31."""
    assert state_of(BOX, at_bearing(deg, 200.0), np.zeros((0, 3)), R) == expected


def test_goal_just_below_the_box_axis_wraps_to_bin_31():
    """θ ∈ [0°, 360°): a goal a hair clockwise of +x is at 359.99…° → bin 31, never 32."""
    goal = (600.0, 300.0 - 1e-9)
    assert state_of(BOX, goal, np.zeros((0, 3)), R) == 31


def test_goal_bits_are_in_the_box_frame():
    """§3.4.3.1: θ is relative to the box pose; a box turned 90° sees a goal above it at 0°."""
    pose = (400.0, 300.0, math.pi / 2)
    assert state_of(pose, (400.0, 500.0), np.zeros((0, 3)), R) == 0


@pytest.mark.parametrize("deg, bit", [(0.5, 5), (44.9, 5), (45.1, 6), (135.1, 8), (180.5, 9), (315.1, 12), (359.5, 12)])
def test_obstacle_sector_sets_its_bit(deg: float, bit: int):
    """Fig 3.15: 8 sectors of 45°, sector k ↔ bit 5 + k, boundaries at multiples of 45°."""
    ox, oy = at_bearing(deg)
    code = state_of(BOX, (600.0, 300.0), np.array([[ox, oy, 5.0]]), R)
    assert code == 1 << bit


def test_obstacle_sector_wraps_at_360_degrees():
    """An obstacle a hair clockwise of the box's +x axis lies in sector 7 (bit 12), not 0."""
    code = state_of(BOX, (600.0, 300.0), np.array([[460.0, 300.0 - 1e-9, 5.0]]), R)
    assert code == 1 << 12


def test_thesis_example_high_bits_10100100():
    """Fig 3.15's example: high bits 10100100 = sectors 7, 5 and 2 occupied."""
    obstacles = np.array([[*at_bearing(100.0), 5.0], [*at_bearing(250.0), 5.0], [*at_bearing(330.0), 5.0]])
    code = state_of(BOX, (600.0, 300.0), obstacles, R)
    assert code >> 5 == 0b10100100
    assert decode_state(code) == ((2, 5, 7), 0)


def test_thesis_state_64_is_one_obstacle_in_sector_one_goal_ahead():
    """Fig 3.19: state "1000000" (= 64) is bit 6 set: an obstacle at 45°–90°, goal in bin 0."""
    code = state_of(BOX, at_bearing(5.0, 300.0), np.array([[*at_bearing(60.0), 8.0]]), R)
    assert code == 64


def test_obstacle_detected_when_its_disc_meets_the_detection_disc():
    """§3.5.2 / docs/architecture.md §3: detected iff centre distance < R + r (80 < 72 + 10, 90 > 82)."""
    near = np.array([[480.0, 300.0, 10.0]])
    far = np.array([[490.0, 300.0, 10.0]])
    assert state_of(BOX, (600.0, 300.0), near, R) == 1 << 5
    assert state_of(BOX, (600.0, 300.0), far, R) == 0


def test_several_obstacles_in_one_sector_set_one_bit():
    """Fig 3.15: a bit says "at least one obstacle" in the sector."""
    obstacles = np.array([[*at_bearing(10.0), 5.0], [*at_bearing(30.0, 50.0), 5.0]])
    assert state_of(BOX, (600.0, 300.0), obstacles, R) == 1 << 5


def test_decode_rejects_codes_outside_13_bits():
    with pytest.raises(ValueError, match="8192"):
        decode_state(8192)
