"""A robot's place in the team (thesis §2.8: robots join, die and come back): registering with
the env, waiting for the team to assemble, following the env's liveliness, riding out a link
that drops (issue #31), and registering again after the env came back or dropped this robot."""

from __future__ import annotations

import logging
import threading
import time
from typing import Any, Callable, TypeVar

from protocol.interfaces import Method
from protocol.keys import ENV, Keys
from protocol.models import ErrorKind, Message, RobotData, RoundState
from transport.rpc import CallTimeout, EnvClient, RemoteError, Unreachable
from transport.base import Presence
from robot_agent.inbox import ENV_GONE, Inbox, Stopped
from transport.executor import Executor

__all__ = ["Membership", "EnvLost", "TeamMismatch", "LinkLost", "PatientEnvClient"]

log = logging.getLogger(__name__)

_PROBE_TIMEOUT = 0.5  # one call of the probe: the env on a LAN answers in milliseconds
_FIRST_PAUSE, _LONGEST_PAUSE = 0.1, 0.5  # the probe's backoff: a link back is noticed within a second


class EnvLost(Exception):
    """The env service went away mid-round (its liveliness token was deleted)."""


class TeamMismatch(ValueError):
    """This robot was started for another team than the env runs."""


class LinkLost(Exception):
    """The env did not answer for the whole grace period: the robot gives up (and keeps its tables)."""

    def __init__(self, grace: float) -> None:
        super().__init__(f"the env did not answer for {grace:g} s (--link-grace {grace:g})")
        self.grace = grace


Rep = TypeVar("Rep", bound=Message)


class PatientEnvClient(EnvClient):
    """The env as a robot calls it: a call that meets silence (no reply: the link dropped, or
    the env is gone) waits for the env to answer again (``on_silence``, `Membership.ride_out`)
    and is made again, if it is safe to repeat. So a dropped link costs a robot time, not its
    place in the code it was at."""

    on_silence: Callable[[str], float] | None = None

    def invoke(self, meth: Method[Any, Rep], request: Message | None, timeout: float | None) -> Rep:
        while True:
            try:
                return super().invoke(meth, request, timeout)
            except (Unreachable, CallTimeout) as exc:
                if self.on_silence is None or not meth.idempotent:
                    raise
                self.on_silence(str(exc))


class Membership:
    """Registration and recovery; every wait spins the robot's executor (so the robot keeps
    answering, and learns when the env comes back) and is cut short by ``stop`` (`Stopped`)."""

    def __init__(self, robot_id: int, n_robots: int, env: EnvClient, keys: Keys, force: float, inbox: Inbox,
                 stop: threading.Event, executor: Executor, link_grace: float = 60.0) -> None:
        if not link_grace > 0:
            raise ValueError(f"link_grace: must be > 0 seconds, got {link_grace}")
        self.robot_id, self.n_robots, self.env, self.keys, self.force = robot_id, n_robots, env, keys, force
        self._inbox, self._stop, self._executor = inbox, stop, executor
        self.link_grace = link_grace
        self._probe = EnvClient(env.transport, env.key_of, timeout=_PROBE_TIMEOUT, retries=0)
        self.env_up = True
        self._came_back = False  # the env's token returned since the last probe
        self.env_run = ""  # the env run this robot registered with (RoundState.env_run)
        self.away: list[float] = []  # how long each of those lasted, in seconds

    def env_presence(self, alive: bool) -> None:
        """The env's liveliness token came or went (the process's watch, on the robot's executor)."""
        self._came_back = alive and not self.env_up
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
        self.env_run = self.check_team().env_run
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

    def await_env(self) -> None:
        """Until the env answers and its token is back (in slices: a stop must not wait for the env);
        `LinkLost` after ``link_grace`` s."""
        if not self._answers():
            self.ride_out("its liveliness token went")
        deadline = time.monotonic() + self.link_grace
        while not self._spin(lambda: self.env_up, 0.1):  # the token's PUT may trail the first answer
            self._check_stop()
            if time.monotonic() > deadline:
                raise LinkLost(self.link_grace)

    def await_first_env(self, watch: Presence, timeout: float) -> None:
        """Until the env's token is seen for the first time: the env declares it after its
        queryables, so from then on every method is served (a robot may start first)."""
        deadline = time.monotonic() + timeout
        while not watch.wait_for(lambda alive: self.keys.alive(ENV) in alive, 0.1):
            self._check_stop()
            if time.monotonic() > deadline:
                raise TimeoutError(f"no env for world {self.keys.world!r} appeared within {timeout:.0f} s")

    def check_team(self) -> RoundState:
        """The env's team must be the one this robot was started for: a robot outside it would
        find nobody serving its keys, one of a smaller team would wait for robots that never come.
        The team's size is the length of the round state's per-robot slots; the state is returned."""
        state = self.env.get_round_state()
        team = len(state.chosen)
        if team != self.n_robots or not 0 <= self.robot_id < team:
            raise TeamMismatch(f"the env of world {self.keys.world!r} runs a team of {team} (robots 0..{team - 1}); "
                               f"this robot was started as robot {self.robot_id} of {self.n_robots} "
                               f"(--id, --robots): start it with --robots {team} and an --id in 0..{team - 1}")
        return state

    def ride_out(self, why: str) -> float:
        """The env stopped answering: say so once, and ask again with backoff (the robot keeps
        serving meanwhile) until it answers; returns the seconds it was away. `LinkLost` after
        ``link_grace`` s of silence, `Stopped` on a stop."""
        log.warning("robot %d: lost the env (%s); waiting up to %g s for it (--link-grace)", self.robot_id, why,
                    self.link_grace)
        t0 = time.monotonic()
        pause = _FIRST_PAUSE
        while not self._answers():
            self._check_stop()
            left = self.link_grace - (time.monotonic() - t0)
            if left <= 0:
                raise LinkLost(self.link_grace)
            self._came_back = False
            came_back = self._spin(lambda: self._came_back, min(pause, left))  # its token's return: ask at once
            pause = _FIRST_PAUSE if came_back else min(pause * 2, _LONGEST_PAUSE)
        away = time.monotonic() - t0
        self.away.append(away)
        log.warning("robot %d: the env answers again after %.1f s", self.robot_id, away)
        return away

    def _answers(self) -> bool:
        """Does the env answer at all (a refusal is an answer)?"""
        try:
            self._probe.get_round_state()
        except (Unreachable, CallTimeout):
            return False
        except RemoteError:
            pass
        return True

    @staticmethod
    def lost_place(exc: RemoteError) -> bool:
        """Does this failed call mean the robot lost its place (dropped from the team, or not
        known to the env that answers now), so it should register again rather than fail?"""
        return exc.kind in (ErrorKind.NOT_MEMBER, ErrorKind.UNKNOWN_ROBOT)
