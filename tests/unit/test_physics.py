"""The pymunk physics world (docs/architecture.md §7): a box with mass and ground friction, robots that
drive to their contact points and push with constant force F for Δt (§6.5's two-step
strategy), the transport FSA (Fig 2.10) walked by each robot."""

from __future__ import annotations

import math

import pytest
from pydantic import ValidationError

from world.backends import make_world
from world.config import WorldConfig
from world.physics import PhysicsWorld
from world.kinematic import World
from robot_model.behaviours.transport import AVOID, CARRY, MEASURE, MOVE, SEARCH, SIGNAL


def physics(n_robots: int = 3, **kw) -> PhysicsWorld:
    world = make_world(WorldConfig(backend="physics", n_robots=n_robots, max_steps=20, **kw))
    assert isinstance(world, PhysicsWorld)
    world.reset(1)
    return world


def test_configuration_selects_the_backend_and_kinematic_stays_the_default():
    assert type(make_world(WorldConfig())) is World
    with pytest.raises(ValidationError, match="backend"):
        WorldConfig(backend="quantum")


def test_two_robots_pushing_from_below_move_the_box_up_and_one_alone_cannot():
    """Ground friction μ·m·g = 15 exceeds one robot's F = 10 (a heavy box needs the team);
    two pushes along +y (a3, a4 of Fig 3.16) move it up without turning it."""
    two = physics(2)
    two.set_layout((400.0, 300.0, 0.0), (400.0, 600.0), [])
    r = two.step([2, 3])
    x, y, a = two.pose
    assert y - 300.0 > 0.5 and abs(x - 400.0) < 0.2 and abs(a) < 0.01
    assert r.r_distance > 0 and r.moved
    one = physics(1)
    one.set_layout((400.0, 300.0, 0.0), (400.0, 600.0), [])
    one.step([2])
    assert math.dist(one.pose[:2], (400.0, 300.0)) < 0.05  # only the nudge of touching it


def test_a_robot_out_of_the_team_stays_parked_while_the_others_push():
    """§2.8 in the physics world: slot −1 (a robot that died) neither drives nor pushes; the
    two that remain still move the box (2·F = 20 > μ·m·g = 15)."""
    world = physics(3)
    world.set_layout((400.0, 300.0, 0.0), (400.0, 600.0), [])
    parked = tuple(world.robots[1].position)
    r = world.step([2, -1, 3])
    assert math.dist(tuple(world.robots[1].position), parked) < 1.0
    assert world.pose[1] - 300.0 > 0.5 and r.moved
    assert world.last_trace.contact_force[1] == 0.0


def test_robots_go_round_the_box_to_their_sites_without_touching_it():
    """Move to a Location: from the start ring, every robot reaches its site, and the box
    only moves because of the pushes (its heading stays put for a symmetric push)."""
    world = physics(2)
    world.set_layout((400.0, 300.0, 0.0), (400.0, 600.0), [])
    world.step([4, 5])  # both from the top: one robot starts on the far side
    assert world.last_trace.reached_sites == [True, True]
    assert world.pose[1] < 300.0 and abs(world.pose[2]) < 0.01  # pushed down, not turned


def test_each_step_walks_formation_signal_carry_and_a_collision_cancels_carry():
    """Fig 2.10 in a physics round: Move to a Location → Signal → Carry, and when the box
    hits an obstacle during Carry the robot reports it and re-plans its formation."""
    world = physics(2)
    hw = world.config.box_width / 2
    world.set_layout((400.0, 300.0, 0.0), (400.0, 600.0), [(400.0, 300.0 + hw + 20.0 + 0.3, 20.0)])
    world.step([2, 3])
    assert world.last_trace.collided
    for run in world.fsa:
        assert run.visited[:6] == [SEARCH, MEASURE, MOVE, SIGNAL, CARRY, MOVE]
        assert run.outputs == ["report_collision"]
    world.set_layout((400.0, 300.0, 0.0), (400.0, 600.0), [])
    world.step([2, 3])
    assert not world.last_trace.collided and all(run.outputs == ["next_action"] for run in world.fsa)


def test_set_layout_refuses_a_box_inside_an_obstacle_and_changes_nothing():
    world = physics(2)
    before = world.pose.copy()
    with pytest.raises(ValueError, match="overlaps an obstacle"):
        world.set_layout((400.0, 300.0, 0.0), (400.0, 600.0), [(400.0, 300.0, 30.0)])
    assert (world.pose == before).all()


def test_robots_wander_until_one_sees_the_box_and_that_one_leads():
    """§3.3.3: scattered out of sight, the robots wander; the first to see the box broadcasts
    it (every robot's FSA leaves Find Object) and takes the leader role."""
    from world.config import PhysicsParams

    world = make_world(WorldConfig(backend="physics", max_steps=5, physics=PhysicsParams(search=True)))
    world.reset(2)
    assert isinstance(world, PhysicsWorld) and world.leader is not None and world.search_time > 0
    sight = world.config.physics.sight
    dists = [math.dist(b.position, world.box.position) for b in world.robots]
    assert dists[world.leader] < sight
    assert all(run.visited == [SEARCH, MEASURE, MOVE] for run in world.fsa)
    result = world.step([0, 2, 3])  # then the team pushes as usual
    assert result.moved


@pytest.mark.parametrize("bearing", [80.0, 90.0, 100.0])
def test_an_obstacle_on_the_way_round_triggers_avoidance_and_the_robots_still_reach_their_sites(bearing):
    """Fig 2.10: Move to a Location ⇄ Obstacle Avoidance (a competitive composite, Fig 2.7)."""
    world = physics(2)
    ring = math.hypot(60, 40) + world.config.physics.standoff + world.config.robot_radius + 4 * world.config.robot_radius + 6
    posts = [(400 + ring * math.cos(math.radians(a)), 300 + ring * math.sin(math.radians(a)), 8.0)
             for a in (bearing, bearing + 180)]  # either way round passes one
    world.set_layout((400.0, 300.0, 0.0), (400.0, 600.0), posts)
    world.step([0, 1])  # the two robots change sides
    assert world.last_trace.reached_sites == [True, True]
    for run in world.fsa:
        assert AVOID in run.visited and run.visited[run.visited.index(AVOID) + 1] == MOVE
        assert run.visited[-3:] == [SIGNAL, CARRY, MOVE]


def test_hybrid_control_holds_each_push_at_the_robots_force_F():
    """§6.5: with L = diag(0, 1, 1) the contact force along the normal is servoed to F
    (= 10, §3.5.3.4) while the box is under way."""
    world = physics(2)
    world.set_layout((400.0, 300.0, 0.0), (400.0, 600.0), [])
    world.step([2, 3])
    for force in world.last_trace.contact_force:
        assert force == pytest.approx(10.0, rel=0.25)
