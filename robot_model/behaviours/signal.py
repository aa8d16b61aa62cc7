"""The communication behaviour that synchronises a formation (Fig 2.9's Signal, CAMPOUT's
Signal/Wait): on activation a robot signals that it is in place; it succeeds once every
robot of the team has. The channel is pluggable: the env's readiness barrier in the
distributed system, a shared set in the physics world."""

from __future__ import annotations

from typing import Protocol

from robot_model.behaviours.core import Behaviour, Status

__all__ = ["SignalChannel", "TeamBoard", "Signal"]


class SignalChannel(Protocol):
    def signal(self, robot_id: int) -> None: ...

    def signalled(self) -> frozenset[int]: ...


class TeamBoard:
    """A channel for robots that share one process (the simulated team)."""

    def __init__(self) -> None:
        self._ids: set[int] = set()

    def signal(self, robot_id: int) -> None:
        self._ids.add(robot_id)

    def signalled(self) -> frozenset[int]:
        return frozenset(self._ids)

    def clear(self) -> None:
        self._ids.clear()


class Signal(Behaviour):
    def __init__(self, robot_id: int, team: frozenset[int], channel: SignalChannel) -> None:
        super().__init__(f"signal[{robot_id}]")
        if robot_id not in team:
            raise ValueError(f"robot {robot_id} is not in the team {sorted(team)}")
        self.robot_id, self.team, self.channel = robot_id, team, channel

    def initialise(self) -> None:
        self.channel.signal(self.robot_id)

    def update(self) -> Status:
        return Status.SUCCESS if self.team <= self.channel.signalled() else Status.RUNNING
