"""The env service's envServerInterface semantics (thesis Appendix; docs/architecture.md §5): robot
registry, readiness barrier, box response and global reward, wake-ups and events —
served over the in-process transport, with bad requests refused and nothing changed."""

from __future__ import annotations

import numpy as np
import pytest

from world.config import WorldConfig
from env_service.service import EnvService, Publish, Wake
from world.kinematic import World
from protocol.interfaces import ENV_INTERFACE
from protocol.codec import Packed
from protocol.keys import Keys
from protocol.models import (Pose, RobotData, RobotId, RoundEvent, SetBoxPose, SetRobotAction, SetRobotStatus,
                             StepEvent, StepQuery)
from transport.rpc import EnvClient, RemoteError, serve_interface
from transport.inprocess import InProcessTransport

CFG = WorldConfig(max_steps=4)


@pytest.fixture
def env():
    notices: list = []
    service = EnvService(World(CFG), seed=3, notify=notices.append)
    transport = InProcessTransport()
    keys = Keys("t")
    serve_interface(transport, ENV_INTERFACE, service, keys.env_rpc)
    client = EnvClient(transport, keys.env_rpc, backoff=0.0)
    return service, client, notices


def register_all(client: EnvClient, n: int = 3) -> None:
    for i in range(n):
        assert client.add_robot(RobotData(robot_id=i, url=f"sqkf/t/robot/{i}")).robot_id == i


def play_to_the_cap(client: EnvClient) -> None:
    """Every robot pushes with its own action until the round's step cap."""
    for _ in range(CFG.max_steps):
        for i in range(3):
            client.set_robot_action(SetRobotAction(robot_id=i, action=i))
            client.set_robot_ready(RobotId(robot_id=i))


def test_add_robot_returns_the_id_and_lists_the_robot(env):
    _, client, _ = env
    register_all(client)
    assert client.get_robot_url_list().urls == ("sqkf/t/robot/0", "sqkf/t/robot/1", "sqkf/t/robot/2")


def test_the_same_registration_again_is_a_retry_and_changes_nothing(env):
    """addRobot (Appendix) over a lossy link: a repeat of a registration whose reply was lost
    is answered as the first was, so the call is safe to retry."""
    service, client, _ = env
    client.add_robot(RobotData(robot_id=1, url="first"))
    assert client.add_robot(RobotData(robot_id=1, url="first")).robot_id == 1
    assert client.get_robot_url_list().urls == ("first",)


def test_duplicate_registration_is_refused_and_changes_nothing(env):
    service, client, _ = env
    client.add_robot(RobotData(robot_id=1, url="first"))
    with pytest.raises(RemoteError) as err:
        client.add_robot(RobotData(robot_id=1, url="second"))
    assert err.value.kind == "duplicate"
    assert service.robots[1].url == "first"


def test_unknown_robot_is_refused(env):
    _, client, _ = env
    register_all(client)
    with pytest.raises(RemoteError, match="unknown_robot"):
        client.set_robot_status(SetRobotStatus(robot_id=7, status=False))


def test_ready_without_an_action_is_the_wrong_phase(env):
    service, client, _ = env
    register_all(client)
    with pytest.raises(RemoteError, match="wrong_phase"):
        client.set_robot_ready(RobotId(robot_id=0))
    assert service.ready == set()


def test_barrier_applies_the_box_response_only_when_all_are_ready(env):
    """§6.3 / docs/architecture.md §5: the env steps when the last robot is ready, with the global reward
    of eq 3.18 for the joint action, then clears readiness and publishes the step event that
    wakes every robot with the reward and new box pose."""
    service, client, notices = env
    register_all(client)
    reference = World(CFG)
    reference.reset(3)
    expected = reference.step([0, 2, 3])
    for i, a in enumerate((0, 2, 3)):
        client.set_robot_action(SetRobotAction(robot_id=i, action=a))
        assert not client.all_robot_ready().value
        client.set_robot_ready(RobotId(robot_id=i))
    assert client.get_global_reward().value == pytest.approx(expected.reward)
    pose = client.get_box_pose().pose
    np.testing.assert_allclose([pose.x, pose.y, pose.theta], reference.pose)
    assert not client.all_robot_ready().value
    events = [n.event.message() if isinstance(n.event, Packed) else n.event for n in notices
              if isinstance(n, Publish)]
    assert isinstance(events[0], StepEvent) and events[0].actions == (0, 2, 3)
    assert events[0].reward == pytest.approx(expected.reward)
    np.testing.assert_allclose([events[0].box.x, events[0].box.y, events[0].box.theta], reference.pose)


def test_action_cannot_change_once_ready(env):
    service, client, _ = env
    register_all(client)
    client.set_robot_action(SetRobotAction(robot_id=0, action=1))
    client.set_robot_ready(RobotId(robot_id=0))
    with pytest.raises(RemoteError, match="wrong_phase"):
        client.set_robot_action(SetRobotAction(robot_id=0, action=4))
    assert service.actions[0] == 1


def test_round_end_is_published(env):
    """§3.4.4: the round ends at the step cap; a RoundEvent reports it."""
    service, client, notices = env
    register_all(client)
    play_to_the_cap(client)
    rounds = [n.event for n in notices if isinstance(n, Publish) and isinstance(n.event, RoundEvent)]
    assert len(rounds) == 1 and rounds[0].steps == CFG.max_steps
    assert client.get_round_state().done


def test_next_round_starts_when_every_robot_has_acknowledged_the_end(env):
    """§3.4.4: a new round (new layout) starts once all robots have learned from the last
    step; readiness while the round is over is that acknowledgement."""
    service, client, notices = env
    register_all(client)
    play_to_the_cap(client)
    goal_before = client.get_goal().point
    for i in range(2):
        client.set_robot_ready(RobotId(robot_id=i))
    assert client.get_round_state().done and client.get_goal().point == goal_before
    client.set_robot_ready(RobotId(robot_id=2))
    state = client.get_round_state()
    assert not state.done and state.round == 1 and state.step == 0
    assert client.get_goal().point != goal_before
    assert notices[-1] == Wake((0, 1, 2))


def test_box_pose_overlapping_an_obstacle_is_refused_and_unchanged(env):
    service, client, _ = env
    ox, oy, _r = service.world.obstacles[0]
    before = client.get_box_pose().pose
    with pytest.raises(RemoteError, match="overlaps"):
        client.set_box_pose(SetBoxPose(pose=Pose(x=float(ox), y=float(oy), theta=0.0)))
    assert client.get_box_pose().pose == before


def test_obstacle_group_lists_present_obstacles():
    """§4.3 dynamic obstacles: after a step in which every removable obstacle flips, the group
    lists exactly the obstacles present, and the world version says it changed."""
    cfg = CFG.model_copy(update={"dynamic_rate": 1.0})
    service = EnvService(World(cfg), seed=3)
    transport, keys = InProcessTransport(), Keys("t")
    serve_interface(transport, ENV_INTERFACE, service, keys.env_rpc)
    client = EnvClient(transport, keys.env_rpc, backoff=0.0)
    assert len(client.get_obstacle_group().obstacles) == cfg.n_obstacles
    register_all(client)
    for i in range(3):
        client.set_robot_action(SetRobotAction(robot_id=i, action=i))
        client.set_robot_ready(RobotId(robot_id=i))
    present = {(float(o[0]), float(o[1])) for o, on in zip(service.world.obstacles, service.world.active) if on}
    assert len(present) < cfg.n_obstacles  # some removable obstacle went
    assert {(o.x, o.y) for o in client.get_obstacle_group().obstacles} == present
    assert client.get_round_state().world_version == 1


def test_awake_robot_asks_the_wiring_to_wake_that_robot(env):
    _, client, notices = env
    register_all(client)
    client.awake_robot(RobotId(robot_id=2))
    assert notices[-1] == Wake((2,))


def _steps(notices: list) -> list[StepEvent]:
    return [n.event.message() for n in notices if isinstance(n, Publish) and isinstance(n.event, Packed)]


def test_a_robot_that_dies_with_the_rest_ready_lets_the_step_go_on_without_it(env):
    """§2.8: the team goes on without a failed member; its slot of the joint action is absent (−1)."""
    service, client, notices = env
    register_all(client)
    for i in (0, 2):
        client.set_robot_action(SetRobotAction(robot_id=i, action=i))
        client.set_robot_ready(RobotId(robot_id=i))
    assert _steps(notices) == []
    assert service.mark_presence(1, False)
    [event] = _steps(notices)
    assert event.actions == (0, -1, 2) and event.members == (0, 2)
    with pytest.raises(RemoteError, match="not_member"):
        client.set_robot_action(SetRobotAction(robot_id=1, action=1))


def _served(service: EnvService) -> EnvClient:
    transport, keys = InProcessTransport(), Keys("t")
    serve_interface(transport, ENV_INTERFACE, service, keys.env_rpc)
    return EnvClient(transport, keys.env_rpc, backoff=0.0)


def _team_step(client: EnvClient, robots: tuple[int, ...]) -> None:
    for i in robots:
        client.set_robot_action(SetRobotAction(robot_id=i, action=i))
        client.set_robot_ready(RobotId(robot_id=i))


def _round_end(client: EnvClient, robots: tuple[int, ...]) -> None:
    """Every member has learned from the last step: the next round starts."""
    for i in robots:
        client.set_robot_ready(RobotId(robot_id=i))


def test_a_dead_robot_may_register_again_and_plays_from_the_next_round(env):
    """Rejoin (issue #31): add_robot is accepted for a robot that left (another robot claiming its
    id is a duplicate, the same registration again a retry); it takes part from the next round,
    so the rounds it plays are whole from their start."""
    service, client, notices = env
    register_all(client)
    service.mark_presence(1, False)
    client.add_robot(RobotData(robot_id=1, url="sqkf/t/robot/1"))
    with pytest.raises(RemoteError, match="duplicate"):
        client.add_robot(RobotData(robot_id=1, url="sqkf/t/impostor"))
    assert client.add_robot(RobotData(robot_id=1, url="sqkf/t/robot/1")).robot_id == 1
    assert client.get_round_state().members == (0, 2)
    with pytest.raises(RemoteError, match="joins the team at the next round"):
        client.set_robot_action(SetRobotAction(robot_id=1, action=1))
    for _ in range(CFG.max_steps):
        _team_step(client, (0, 2))
    assert {e.members for e in _steps(notices)} == {(0, 2)}
    _round_end(client, (0, 2))
    assert client.get_round_state().round == 1 and client.get_round_state().members == (0, 1, 2)


def test_with_rejoin_at_step_a_robot_that_came_back_plays_from_the_next_step():
    """The named variant ``rejoin_at="step"`` (the first design, §2.8): a robot registered again
    takes part from the step after its registration, mid-round."""
    notices: list = []
    service = EnvService(World(CFG), seed=3, notify=notices.append, rejoin_at="step")
    client = _served(service)
    register_all(client)
    service.mark_presence(1, False)
    client.add_robot(RobotData(robot_id=1, url="sqkf/t/robot/1"))
    with pytest.raises(RemoteError, match="joins the team at the next step"):
        client.set_robot_action(SetRobotAction(robot_id=1, action=1))
    _team_step(client, (0, 2))
    [event] = _steps(notices)
    assert event.members == (0, 1, 2)
    assert client.get_round_state().members == (0, 1, 2)


def test_a_steps_event_is_given_again_as_it_went_out_and_an_unapplied_step_is_not_held(env):
    """A robot whose link dropped while it waited for the box response asks for that step's event
    (issue #31): the env answers with the event it published; for a step it never applied it
    says so (not_held), so the robot learns nothing it was not in."""
    service, client, notices = env
    register_all(client)
    _team_step(client, (0, 1, 2))
    _team_step(client, (0, 1, 2))
    published = _steps(notices)
    assert [client.get_step_event(StepQuery(round=0, step=k)) for k in (0, 1)] == published
    with pytest.raises(RemoteError, match="not_held"):
        client.get_step_event(StepQuery(round=0, step=2))
    with pytest.raises(RemoteError, match="not_held"):
        client.get_step_event(StepQuery(round=5, step=0))


def test_the_events_of_the_round_before_last_are_let_go(env):
    """The env holds the steps of this round and the last one, not a session's worth."""
    service, client, _ = env
    register_all(client)
    for _ in range(3):
        play_to_the_cap(client)
        _round_end(client, (0, 1, 2))
    assert client.get_round_state().round == 3
    client.get_step_event(StepQuery(round=2, step=0))
    with pytest.raises(RemoteError, match="not_held"):
        client.get_step_event(StepQuery(round=1, step=0))


def test_an_env_started_at_a_later_round_draws_that_rounds_layout_and_serves_the_held_steps():
    """An env restarted on its event log goes on with the next round's number and layout (as the
    first run would have drawn them), and answers for the steps of the interrupted round."""
    first = EnvService(World(CFG), seed=3)
    client = _served(first)
    register_all(client)
    play_to_the_cap(client)
    _round_end(client, (0, 1, 2))
    expected_goal = client.get_goal().point  # round 1's layout
    held = [("first", first.get_step_event(StepQuery(round=0, step=k)).model_dump(mode="json"))
            for k in range(CFG.max_steps)]
    again = _served(EnvService(World(CFG), seed=3, first_round=1, held=held, env_run="again"))
    assert again.get_round_state().round == 1
    assert again.get_goal().point == expected_goal
    assert again.get_step_event(StepQuery(round=0, step=2, env_run="first")).step == 2
    with pytest.raises(RemoteError, match="not_held"):  # a step of that number, but played with another run
        again.get_step_event(StepQuery(round=0, step=2, env_run="another"))


def test_a_team_re_formed_without_a_member_is_logged(env, caplog):
    """§2.8: the team goes on without a robot that died, on purpose and in the log: the next
    step's team is named when it changes."""
    service, client, _ = env
    register_all(client)
    with caplog.at_level("INFO", logger="env_service.service"):
        service.mark_presence(1, False)
        for i in (0, 2):
            client.set_robot_action(SetRobotAction(robot_id=i, action=i))
            client.set_robot_ready(RobotId(robot_id=i))
    assert any("the team is now robots [0, 2] of 3" in r.getMessage() for r in caplog.records)


def test_after_the_whole_team_left_one_robot_alone_starts_no_round(env):
    """A long-running env serves team after team (§2.8's membership): once every robot has gone,
    a robot registering alone is not a team; the next round starts when all n have registered."""
    service, client, _ = env
    register_all(client)
    for i in range(3):
        service.mark_presence(i, False)
    client.add_robot(RobotData(robot_id=2, url="sqkf/t/robot/2"))
    assert client.get_round_state().members == ()
    with pytest.raises(RemoteError):
        client.set_robot_action(SetRobotAction(robot_id=2, action=0))
    for i in (0, 1):
        client.add_robot(RobotData(robot_id=i, url=f"sqkf/t/robot/{i}"))
    assert client.get_round_state().members == (0, 1, 2)


def test_a_team_back_after_all_of_it_went_mid_step_plays_on_at_the_next_step_number(env):
    """§4.2.1, Fig 4.2 and issue #31: a team that all went during a step (the env's link cut)
    and registered again plays that step anew under the next number, the world unmoved. A
    report sent for the old number before the cut, arriving late, is then a stale call that
    records nothing, so the new step's actions cannot mix with the old ones."""
    service, client, notices = env
    register_all(client)
    client.set_robot_action(SetRobotAction(robot_id=0, action=4, step=0))
    box_before = client.get_box_pose().pose
    for i in range(3):
        service.mark_presence(i, False)
    register_all(client)
    client.set_robot_action(SetRobotAction(robot_id=1, action=4, step=0))  # held back by the link
    state = client.get_round_state()
    assert (state.round, state.step, state.members, state.chosen) == (0, 1, (0, 1, 2), (-1, -1, -1))
    assert client.get_box_pose().pose == box_before and _steps(notices) == []
    for i in range(3):
        client.set_robot_action(SetRobotAction(robot_id=i, action=i, step=1))
        client.set_robot_ready(RobotId(robot_id=i, step=1))
    assert [(e.step, e.actions) for e in _steps(notices)] == [(1, (0, 1, 2))]


def test_a_retried_step_call_for_an_applied_step_changes_nothing(env):
    """A lossy link retries a call whose reply was lost: stating its step, the retry of an
    applied step is ignored rather than counted for the next step."""
    service, client, notices = env
    register_all(client)
    for i in range(3):
        client.set_robot_action(SetRobotAction(robot_id=i, action=i, step=0))
        client.set_robot_ready(RobotId(robot_id=i, step=0))
    client.set_robot_action(SetRobotAction(robot_id=2, action=2, step=0))
    client.set_robot_ready(RobotId(robot_id=2, step=0))
    state = client.get_round_state()
    assert state.step == 1 and state.ready == () and state.chosen == (-1, -1, -1)
    assert len(_steps(notices)) == 1


def test_the_round_state_shows_the_actions_chosen_so_far(env):
    """What a robot rebuilds a lost action list from (each robot sets its action after handing the list on)."""
    _, client, _ = env
    register_all(client)
    client.set_robot_action(SetRobotAction(robot_id=0, action=4))
    assert client.get_round_state().chosen == (4, -1, -1)


def test_a_robot_scoped_call_on_another_robots_key_is_refused_and_changes_nothing():
    """Each robot calls setRobotAction & co. on its own key (env/rpc/<method>/robot/<id>), so access
    rules can tell robots apart; there a robot_id of another robot is a bad request."""
    from env_service.runtime import EnvRuntime
    from protocol.codec import decode, encode
    from protocol.models import ErrorReply

    transport, keys = InProcessTransport(), Keys("scoped")
    runtime = EnvRuntime(transport, keys, World(CFG), seed=1, trace=False)
    try:
        client = EnvClient(transport, keys.env_rpc, backoff=0.0)
        register_all(client)
        wrong = transport.request(keys.env_robot_rpc("set_robot_action", 1),
                                  encode(SetRobotAction(robot_id=2, action=3)), 1.0)
        assert wrong is not None and not wrong.ok
        assert decode(wrong.payload, ErrorReply).kind == "bad_request"
        assert client.get_round_state().chosen == (-1, -1, -1)
        right = transport.request(keys.env_robot_rpc("set_robot_action", 2),
                                  encode(SetRobotAction(robot_id=2, action=3)), 1.0)
        assert right is not None and right.ok
        assert client.get_round_state().chosen == (-1, -1, 3)
    finally:
        runtime.close()


def test_a_robot_away_for_rounds_can_still_ask_for_its_last_step(env):
    """A robot that reported a step and lost its link before the event reached it may come back
    rounds later (issue #31): the env keeps each robot's last step, however old."""
    service, client, notices = env
    register_all(client)
    _team_step(client, (0, 1, 2))
    service.mark_presence(1, False)
    for _ in range(2):
        for _ in range(CFG.max_steps - client.get_round_state().step):
            _team_step(client, (0, 2))
        _round_end(client, (0, 2))
    assert client.get_round_state().round == 2
    assert client.get_step_event(StepQuery(round=0, step=0)) == _steps(notices)[0]
    with pytest.raises(RemoteError, match="not_held"):  # a step robot 1 was not in, of a round let go
        client.get_step_event(StepQuery(round=0, step=1))


def test_a_robot_let_go_hears_first_that_it_must_register_again(env):
    """Issue #31: the env's host dropped and every robot was let go; a robot whose link comes
    back before it noticed calls as a member still, and is told it is not one (not that the
    team is incomplete), so it registers again instead of stopping on the error."""
    service, client, _ = env
    register_all(client)
    for i in range(3):
        service.mark_presence(i, False)
    with pytest.raises(RemoteError, match="not_member"):
        client.set_robot_action(SetRobotAction(robot_id=0, action=0))
    with pytest.raises(RemoteError, match="not_member"):
        client.set_robot_ready(RobotId(robot_id=0))
