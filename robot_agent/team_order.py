"""The team of the current step in sequence order, as one robot knows it (thesis §4.2.1: each
robot hands its action list to the next; §2.8: the sequence re-forms from the robots that
remain when one dies)."""

from __future__ import annotations

__all__ = ["TeamOrder"]


class TeamOrder:
    def __init__(self, robot_id: int, n_robots: int) -> None:
        self.robot_id, self.n_robots = robot_id, n_robots
        self.members: tuple[int, ...] = tuple(range(n_robots))

    def update(self, members: tuple[int, ...]) -> None:
        """What the env says the team is (an event from before membership existed states none: keep what we know)."""
        if members:
            self.members = members

    def drop(self, robot_id: int) -> None:
        """A teammate left (its status says it is not alive)."""
        self.members = tuple(m for m in self.members if m != robot_id)

    def reset(self) -> None:
        """Everyone, as at the start (after a rejoin: the new env's team will say)."""
        self.members = tuple(range(self.n_robots))

    def __contains__(self, robot_id: int) -> bool:
        return robot_id in self.members

    def predecessor(self) -> int | None:
        """Who hands this robot its action list; None: it starts the sequence."""
        before = [m for m in self.members if m < self.robot_id]
        return before[-1] if before else None

    def successor(self) -> int | None:
        """Who this robot hands its list to; None: it is the last."""
        after = [m for m in self.members if m > self.robot_id]
        return after[0] if after else None
