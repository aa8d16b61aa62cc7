"""Which layouts can be finished at all (§3.5's world, whose layout rules the thesis does not
give): a box carries its inscribed disc wherever it goes, so where that disc is cut off from
the goal no push sequence reaches it, and `solvable_layouts` draws such a round again."""

from __future__ import annotations

import math

import numpy as np
import pytest

from world.config import WorldConfig
from world.kinematic import World
from world.reachability import disc_reaches


def test_a_disc_in_an_open_world_reaches_its_goal():
    assert disc_reaches(np.array([100.0, 100.0]), np.array([800.0, 600.0]), np.zeros((0, 3)), 40.0, 950.0, 700.0)


def test_a_disc_walled_in_by_a_ring_of_obstacles_does_not():
    ring = np.array([(300 + 130 * math.cos(a), 350 + 130 * math.sin(a), 25.0)
                     for a in np.linspace(0, 2 * math.pi, 16, endpoint=False)])
    assert not disc_reaches(np.array([300.0, 350.0]), np.array([800.0, 350.0]), ring, 40.0, 950.0, 700.0)


@pytest.mark.parametrize("gap, passes", [(70.0, False), (95.0, True)])
def test_a_disc_passes_a_gap_between_two_walls_of_obstacles_only_if_it_fits(gap, passes):
    """Two columns of obstacles across the world with one gap: a disc of radius 40 (80 across)
    cannot pass 70 units, and passes 95."""
    below = [350.0 - gap / 2 - 20.0 - 30.0 * k for k in range(13)]
    above = [350.0 + gap / 2 + 20.0 + 30.0 * k for k in range(13)]
    obstacles = np.array([(475.0, y, 20.0) for y in below + above])  # circles 30 apart: no gap but the one
    assert disc_reaches(np.array([150.0, 350.0]), np.array([800.0, 350.0]), obstacles, 40.0, 950.0, 700.0) is passes


def test_solvable_layouts_redraws_only_the_rounds_whose_box_is_walled_in():
    """Round 177 of this seed walls the box in (the optimal search over box poses finds no way
    either); drawn with `solvable_layouts` it alone changes, to a layout the disc can finish."""
    plain, solvable = World(WorldConfig()), World(WorldConfig(solvable_layouts=True))
    plain.seed_rounds(1_000_004)
    solvable.seed_rounds(1_000_004)
    changed = []
    for k in range(200):
        plain.reset()
        solvable.reset()
        if not np.array_equal(plain.obstacles, solvable.obstacles) or not np.array_equal(plain.pose, solvable.pose):
            changed.append(k)
            cfg = solvable.config
            assert disc_reaches(solvable.pose[:2], solvable.goal, solvable.obstacles, cfg.box_width / 2, cfg.width,
                                cfg.height)
    assert changed == [177]
