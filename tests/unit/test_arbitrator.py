"""Learning with planning (thesis §2.4–2.5, Fig 2.3): in a trap where pushing for reward
stalls, the arbitrator detects the local minimum and hands the decisions to the leader's
navigation-function planner until the box has escaped."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from world.config import WorldConfig
from world.kernel import step_box
from world.kinematic import World
from learning.planning.arbitrator import LEARNING, PLANNING, PlanArbitrator
from learning.planning.box_planner import BoxPlanner, local_environment
from learning.planning.navigation import LocalMinimumDetector
from world.scenario import TRAP_BOX as BOX, TRAP_CUP as CUP, TRAP_GOAL as GOAL

CFG = WorldConfig(max_steps=1500, n_obstacles=0)


def trap() -> World:
    world = World(CFG)
    world.reset(0)
    world.set_layout(BOX, GOAL, CUP)
    return world


def reward_greedy(world: World) -> tuple[int, ...]:
    """Stands in for a learner converged to pushing for reward (eq 3.18), as Fig 2.3's did:
    the joint push of distinct actions with the best one-step reward."""
    out = np.zeros(7)
    best, best_r = (0, 1, 2), -math.inf
    for joint in itertools.permutations(range(6), CFG.n_robots):
        pose = world.pose.copy()
        step_box(pose, world.obstacles, world.active, world.goal, np.array(joint), world.forces, world.contacts,
                 world.directions, world.params, out)
        if out[0] > best_r:
            best, best_r = joint, out[0]
    return best


def run(world: World, arbitrator: PlanArbitrator | None, steps: int = 600) -> tuple[bool, int]:
    planner = BoxPlanner(CFG)
    for step in range(steps):
        if arbitrator is None:
            joint = reward_greedy(world)
        else:
            joint = arbitrator.decide(lambda: reward_greedy(world),
                                      lambda: planner.plan(world.pose, world.goal, world.obstacles[world.active]))
        result = world.step(list(joint))
        if arbitrator is not None:
            arbitrator.observe(world.pose, world.goal)
        if result.reached:
            return True, step + 1
    return False, steps


def test_pushing_for_reward_alone_stalls_in_the_trap():
    """Fig 2.3: without planning the box stays in the cup (the goal is never reached)."""
    world = trap()
    reached, _ = run(world, None)
    assert not reached
    assert math.hypot(world.pose[0] - BOX[0], world.pose[1] - BOX[1]) < 130  # still inside the cup


def test_the_arbitrator_and_planner_escape_the_trap_and_hand_back_to_learning():
    """§2.5: a local minimum is detected, the leader's planner takes the team out, and the
    learners decide again once the box is nearer the goal than where it was trapped."""
    arbitrator = PlanArbitrator()
    reached, steps = run(trap(), arbitrator)
    assert reached
    modes = [m for _, m in arbitrator.switches]
    assert modes[:2] == [PLANNING, LEARNING]


def test_arbitrator_switches_after_n_still_positions_and_back_after_escape():
    arb = PlanArbitrator(detector=LocalMinimumDetector(n=3, eps=1.0), escape_margin=10.0)
    goal = (100.0, 0.0)
    assert [arb.observe((0.0, 0.0, 0.0), goal) for _ in range(4)] == [LEARNING, LEARNING, LEARNING, PLANNING]
    assert arb.observe((5.0, 0.0, 0.0), goal) == PLANNING  # 95 from the goal: not yet 10 better than 100
    assert arb.observe((11.0, 0.0, 0.0), goal) == LEARNING
    assert arb.switches == [(4, PLANNING), (6, LEARNING)]


def test_read_as_away_the_learners_decide_again_once_the_box_is_the_margin_from_where_it_was_trapped():
    """§2.5's "away from the local minimum" read as distance from the trap in any direction: a box
    carried sideways, no nearer the goal, hands the rights back; read as nearer, it does not."""
    goal = (100.0, 0.0)
    for release, back in (("away", LEARNING), ("nearer", PLANNING)):
        arb = PlanArbitrator(detector=LocalMinimumDetector(n=3, eps=1.0), escape_margin=10.0, release=release)
        for _ in range(4):
            arb.observe((0.0, 0.0, 0.0), goal)
        assert arb.observe((0.0, 9.0, 0.0), goal) == PLANNING  # 9 from the trap
        assert arb.observe((0.0, 10.5, 0.0), goal) == back  # 10.5 from the trap, 100.6 from the goal


def _first_firing(eps: float, track: list[tuple[float, float]]) -> int | None:
    """The index of the position at which a fresh detector (n = 3) first fires, or None."""
    detector = LocalMinimumDetector(n=3, eps=eps)
    fired = [detector.observe(q) for q in track]
    return fired.index(True) if True in fired else None


def test_an_eps_above_the_longest_step_catches_a_box_pushed_back_and_forth():
    """§2.5's "small positive ε_m": a greedy team caught in a two-step cycle (round 45 of seed 1's
    evaluation layouts) moves the box the longest step the pushes allow (√20 ≈ 4.47) and back, so
    with ε_m = 2 the detector never fires; with ε_m = 5 it fires on the fourth position."""
    cycle = [(115.0, 468.2), (117.0, 464.2)] * 4
    assert _first_firing(2.0, cycle) is None
    assert _first_firing(5.0, cycle) == 3


def test_an_eps_above_the_longest_step_leaves_a_box_pushed_steadily_at_that_speed():
    """The same ε_m = 5 does not take a moving box for a trapped one: three steps of √20 carry it
    13.4 from where they began."""
    step = math.sqrt(20.0)
    assert _first_firing(5.0, [(100.0 + step * k, 300.0) for k in range(12)]) is None


def test_a_release_rule_that_is_neither_reading_is_refused_naming_it():
    with pytest.raises(ValueError, match="release: 'far'"):
        PlanArbitrator(release="far")


def test_planner_follows_the_descent_direction_and_refuses_a_closed_environment():
    planner = BoxPlanner(CFG)
    joint = planner.plan((300.0, 350.0, 0.0), (800.0, 350.0), np.zeros((0, 3)))
    assert len(set(joint)) == 3 and planner.direction((300.0, 350.0, 0.0), (800.0, 350.0), np.zeros((0, 3)))[0] > 0.99
    ring = np.array([(300 + 200 * math.cos(a), 350 + 200 * math.sin(a), 60.0) for a in np.linspace(0, 2 * math.pi, 12,
                                                                                                     endpoint=False)])
    with pytest.raises(ValueError, match="closed"):
        local_environment((300.0, 350.0), (800.0, 350.0), ring, 260.0, 45.0)


def test_in_the_distributed_protocol_the_team_takes_the_leaders_plan_once_planning_holds_the_rights():
    """§2.5 over the step protocol (docs/architecture.md §5): once the arbitrators switch to planning, the
    leader (robot 0) plans the joint push and hands it down the action list; every robot
    takes its place in the plan. Here the detector fires after 3 steps whatever happens."""
    from env_service.runtime import EnvRuntime
    from protocol.codec import decode
    from inprocess import play
    from protocol.keys import Keys
    from protocol.models import StepEvent
    from transport.inprocess import InProcessTransport
    from robot_agent.agent import RobotAgent
    from learning.learners import LearnerConfig, make_team

    cfg = WorldConfig(max_steps=12, n_obstacles=0, fixed_layout={"box": BOX, "goal": GOAL, "obstacles": CUP})
    transport, keys = InProcessTransport(), Keys("arb")
    events: list[StepEvent] = []
    transport.subscribe(keys.env_events, lambda k, p: events.append(decode(p, StepEvent)) if b"StepEvent" in p else None)
    env = EnvRuntime(transport, keys, World(cfg), seed=5)
    never_escape = dict(escape_margin=1e9, max_planning_steps=10**6)
    agents = [RobotAgent(i, lr, transport, keys, 3, wait_timeout=0.5,
                         arbitrator=PlanArbitrator(detector=LocalMinimumDetector(n=3, eps=1e6), **never_escape),
                         planner=BoxPlanner(cfg) if i == 0 else None)
              for i, lr in enumerate(make_team(LearnerConfig(kind="sqkf"), seed=5))]
    play(transport, keys, env, agents, 1)
    assert len(events) == 12
    planner = BoxPlanner(cfg)
    before = [BOX] + [(e.box.x, e.box.y, e.box.theta) for e in events]
    obstacles = np.array(CUP)
    for step, e in enumerate(events):
        if step < 4:  # learning: the detector needs n + 1 = 4 positions
            continue
        assert e.actions == planner.plan(before[step], GOAL, obstacles), f"step {step}"
    assert [a.planned_steps for a in agents] == [8, 8, 8]


def test_only_the_sequential_protocol_takes_an_arbitrator():
    from protocol.keys import Keys
    from transport.inprocess import InProcessTransport
    from robot_agent.agent import RobotAgent
    from learning.learners import LearnerConfig, make_learner

    with pytest.raises(ValueError, match="sequential"):
        RobotAgent(0, make_learner(LearnerConfig(kind="team"), 0, 1), InProcessTransport(), Keys("x"), 3,
                   arbitrator=PlanArbitrator())
