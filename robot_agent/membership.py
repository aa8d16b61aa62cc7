"""A robot's place in the team (thesis §2.8: robots join, die and come back): registering with
the env, waiting for the team to assemble, following the env's liveliness, and registering
again after the env came back or dropped this robot."""

from __future__ import annotations

import threading
import time
from typing import Callable

from protocol.interfaces import ENV_INTERFACE
from protocol.keys import ENV, Keys
from protocol.models import ErrorKind, RobotData
from transport.rpc import EnvClient, RemoteError, Unreachable
from transport.base import Presence
from robot_agent.inbox import ENV_GONE, Inbox, Stopped
from transport.executor import Executor

__all__ = ["Membership", "EnvLost", "TeamMismatch"]

_ENV_METHODS = frozenset(m.name for m in ENV_INTERFACE.methods)


class EnvLost(Exception):
    """The env service went away mid-round (its liveliness token was deleted)."""


class TeamMismatch(ValueError):
    """This robot was started for another team than the env runs."""


class Membership:
    """Registration and recovery; every wait spins the robot's executor (so the robot keeps
    answering, and learns when the env comes back) and is cut short by ``stop`` (`Stopped`)."""

    def __init__(self, robot_id: int, n_robots: int, env: EnvClient, keys: Keys, force: float, inbox: Inbox,
                 stop: threading.Event, executor: Executor) -> None:
        self.robot_id, self.n_robots, self.env, self.keys, self.force = robot_id, n_robots, env, keys, force
        self._inbox, self._stop, self._executor = inbox, stop, executor
        self.env_up = True

    def env_presence(self, alive: bool) -> None:
        """The env's liveliness token came or went (the process's watch, on the robot's executor)."""
        self.env_up = alive
        if not alive:
            self._inbox.put(ENV_GONE)

    def _spin(self, until: Callable[[], bool], timeout: float) -> bool:
        return self._executor.spin_until(lambda: until() or self._stop.is_set(), timeout) and until()

    def _check_stop(self) -> None:
        if self._stop.is_set():
            raise Stopped

    def register(self) -> int:
        """``addRobot`` (idempotent: the env may still hold this robot's registration), after the
        team-size check: at every join, a first one or a rejoin (the env may be another by now)."""
        self._check_stop()
        self.check_team()
        reply = self.env.add_robot(RobotData(robot_id=self.robot_id, url=self.keys.robot_prefix(self.robot_id),
                                             force=self.force))
        return reply.robot_id

    def wait_for_team(self, timeout: float) -> None:
        """Block until this robot is a member of the team: the whole team has registered (so
        every peer is serving), or, joining a team that plays, from its next step on. A team
        that has all gone is not joined one robot at a time: the env waits for all of the next."""
        deadline = time.monotonic() + timeout
        while self.robot_id not in self.env.get_round_state().members:
            self._check_stop()
            if time.monotonic() > deadline:
                raise TimeoutError(f"the team of {self.n_robots} did not assemble within {timeout:.0f} s")
            self._spin(lambda: False, 0.05)

    def await_env(self, timeout: float) -> None:
        """Until the env's token is back (in slices: a stop must not wait for the env)."""
        deadline = time.monotonic() + timeout
        while not self._spin(lambda: self.env_up, 0.1):
            self._check_stop()
            if time.monotonic() > deadline:
                raise TimeoutError(f"the env did not come back within {timeout:.0f} s")

    def await_first_env(self, watch: Presence, timeout: float) -> None:
        """Until the env's token is seen for the first time: the env declares it after its
        queryables, so from then on every method is served (a robot may start first)."""
        deadline = time.monotonic() + timeout
        while not watch.wait_for(lambda alive: self.keys.alive(ENV) in alive, 0.1):
            self._check_stop()
            if time.monotonic() > deadline:
                raise TimeoutError(f"no env for world {self.keys.world!r} appeared within {timeout:.0f} s")

    def check_team(self) -> None:
        """The env's team must be the one this robot was started for: a robot outside it would
        find nobody serving its keys, one of a smaller team would wait for robots that never come.
        The team's size is the length of the round state's per-robot slots."""
        team = len(self.env.get_round_state().chosen)
        if team != self.n_robots or not 0 <= self.robot_id < team:
            raise TeamMismatch(f"the env of world {self.keys.world!r} runs a team of {team} (robots 0..{team - 1}); "
                               f"this robot was started as robot {self.robot_id} of {self.n_robots} "
                               f"(--id, --robots): start it with --robots {team} and an --id in 0..{team - 1}")

    def lost_place(self, exc: RemoteError) -> bool:
        """Does this failed call mean the robot lost its place (dropped from the team, or the env
        gone), so it should register again rather than fail?"""
        if exc.kind in (ErrorKind.NOT_MEMBER, ErrorKind.UNKNOWN_ROBOT):
            return True
        return isinstance(exc, Unreachable) and exc.method in _ENV_METHODS and self._env_down_soon()

    def _env_down_soon(self, grace: float = 2.0) -> bool:
        """An env call found nobody: is the env really gone? (Its token's deletion may lag the call.)"""
        self._spin(lambda: not self.env_up, grace)
        return not self.env_up
