"""A long-running env serves team after team (issue #28 item 4; thesis §2.8: the env keeps
the team's membership, and §3.4: the env ends each round). Every robot counts the rounds
it played from its own start, and that count agrees with the env's round log; a round
never starts short-handed; the team-size check holds at a rejoin as at a first join."""

from __future__ import annotations

import re
import signal

from waiting import wait_until

TEAM, ROUNDS, TEAMS = 3, 2, 3
SUMMARY = re.compile(r"robot (\d+): (\d+) rounds, (\d+) steps")


def _summary(text: str, robot_id: int) -> tuple[int, int]:
    found = [(int(r), int(s)) for i, r, s in SUMMARY.findall(text) if int(i) == robot_id]
    assert len(found) == 1, f"robot {robot_id} said: {text[-800:]!r}"
    return found[0]


def test_three_teams_in_a_row_count_the_rounds_the_env_logged(local_system):
    """Three teams of three processes (ids 0..2), each for --rounds 2, one after the other
    against one env: each robot says it played 2 rounds, of exactly the steps of the env's
    two rounds for that team (§3.4's RoundEvent), and every step of every round was taken
    by the whole team (no round starts short-handed)."""
    with local_system(TEAM, learner="independent", rounds=ROUNDS, seed=11, max_steps=40,
                      logs=True) as system:
        for team in range(TEAMS):
            if team:
                system.start_next_team()
            assert system.wait_robots(240) == [0] * TEAM
            assert wait_until(lambda: len(system.events("RoundEvent")) >= ROUNDS * (team + 1), 20)
        rounds = system.events("RoundEvent")
        assert [r["round"] for r in rounds] == list(range(ROUNDS * TEAMS))
        for team in range(TEAMS):
            steps = sum(r["steps"] for r in rounds[ROUNDS * team:ROUNDS * (team + 1)])
            for i in range(TEAM):
                assert _summary(system.robot_output(i, team + 1).read_text(), i) == (ROUNDS, steps)
        steps = system.events("StepEvent")
        assert steps and all(s["members"] == list(range(TEAM)) for s in steps)


def test_a_robot_rejoining_an_env_of_another_team_size_is_refused_in_one_line(local_system):
    """The team-size check holds at every join (§3.5's sequence of robots 0..n−1): a robot of
    a team of 3 whose env comes back running a team of 4 is told so and exits 2, rather than
    rejoin a team whose sequence it does not know."""
    with local_system(TEAM, learner="independent", rounds=50, seed=4, max_steps=400, pace=100,
                      logs=True) as system:
        assert wait_until(lambda: len(system.events("StepEvent")) > 20, 60)
        system.env_proc.send_signal(signal.SIGKILL)
        system.env_proc.wait(10)
        system.restart_env(["--robots", "4"])
        assert system.wait_robots(120) == [2] * TEAM
        said = system.robot_output(0).read_text()
        assert "runs a team of 4 (robots 0..3)" in said and "start it with --robots 4" in said
        assert "Traceback" not in said
