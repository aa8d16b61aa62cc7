"""What the monitor knows about one world, built only from the traffic it sees: every
message is decoded with the protocol's models, and one that does not decode becomes an
error row instead of an exception."""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

from protocol.codec import DecodeError, decode_any
from protocol.keys import Keys
from protocol.models import (ActionList, Message, RobotState, RobotStatus, RoundEvent, StepEvent, StepReport,
                             TraceBatch, WorldEvent)
from observer.traffic import TrafficStats

__all__ = ["WorldView", "RobotView", "CallStats", "BadMessage"]


@dataclass
class RobotView:
    state: RobotState | None = None
    alive: bool | None = None  # from liveliness / the env's RobotStatus
    last_seen: float = 0.0
    reported: tuple[int, int] | None = None  # (round, step) of its last StepReport
    list_step: int | None = None  # the step of the last action list handed to it (§3.5: SQKF's sequence)
    left: tuple[int, int] | None = None  # (round, step) of the env's last step when it left the team (issue #31)
    back: tuple[int, int] | None = None  # and when it came back after that
    departures: int = 0


@dataclass(frozen=True)
class CallStats:
    service: str
    method: str
    rate: float  # calls per second over the window
    p50_us: float
    p90_us: float
    p99_us: float
    errors: int
    calls: int


@dataclass(frozen=True)
class BadMessage:
    t: float
    key: str
    reason: str


def percentile(sorted_values: list[float], q: float) -> float:
    """Nearest-rank percentile of an ascending list (``q`` in 0..100)."""
    if not sorted_values:
        return math.nan
    rank = max(1, math.ceil(q / 100.0 * len(sorted_values)))
    return sorted_values[rank - 1]


@dataclass
class _Calls:
    recent: deque[tuple[float, float, bool]] = field(default_factory=deque)  # (time seen, latency µs, ok)
    calls: int = 0
    errors: int = 0


class WorldView:
    """Feed it ``ingest(key, payload, t)`` (live or from a recording) and `liveliness`;
    read it through its attributes and `calls`."""

    def __init__(self, world: str = "default", window: float = 5.0, rewards_kept: int = 120,
                 errors_kept: int = 20) -> None:
        self.keys = Keys(world)
        self.window = window
        self.traffic = TrafficStats(window)
        self.world: WorldEvent | None = None
        self.last_step: StepEvent | None = None
        self.rounds: deque[RoundEvent] = deque(maxlen=10)
        self.rewards: deque[float] = deque(maxlen=rewards_kept)
        self.round_reward_sum = 0.0
        self.round_steps = 0
        self.robots: dict[int, RobotView] = {}
        self.processes: dict[str, bool] = {}
        self.errors: deque[BadMessage] = deque(maxlen=errors_kept)
        self.error_count = 0
        self.message_count = 0
        self._calls: dict[tuple[str, str], _Calls] = {}
        self.now = 0.0
        self.started: float | None = None  # the first message's time: rates need a full window
        self.step_times: deque[float] = deque()  # when each step event of the last window came
        self.env_alive: bool | None = None  # the env's liveliness token: None until seen either way
        self.env_since = 0.0  # when the env's token last came or went
        self.env_heard: float | None = None  # when the env last published
        self.lists_seen = False  # whether this world's robots hand action lists on (SQKF) or act at once

    # -- input -------------------------------------------------------------------
    def ingest(self, key: str, payload: bytes, t: float) -> Message | None:
        """One message seen on ``key`` at time ``t`` (seconds); returns it decoded, or None."""
        self.now = max(self.now, t)
        if self.started is None:
            self.started = t
        self.message_count += 1
        try:
            message = decode_any(payload)
        except DecodeError as exc:
            self.traffic.add(key, len(payload), t, error=True)
            self.error_count += 1
            self.errors.append(BadMessage(t, key, str(exc)))
            return None
        self.traffic.add(key, len(payload), t)
        if key.startswith(self.keys.root + "/env/"):
            self.env_heard = t
        self._apply(key, message, t)
        return message

    def liveliness(self, key: str, alive: bool, t: float) -> None:
        """A liveliness token under ``sqkf/<world>/alive/`` came or went."""
        self.now = max(self.now, t)
        name = key.removeprefix(self.keys.root + "/alive/")
        self.processes[name] = alive
        if name == "env" and alive != self.env_alive:
            if alive and self.env_alive is False:
                self._env_restarted()
            self.env_alive, self.env_since = alive, t
        if name.startswith("robot/"):
            try:
                self._presence(int(name.split("/", 1)[1]), alive)
            except ValueError:
                pass

    def _presence(self, robot_id: int, alive: bool) -> None:
        """A robot came or went (its token, or the env's RobotStatus: each change is seen twice)."""
        view = self._robot(robot_id)
        where = (self.last_step.round, self.last_step.step) if self.last_step is not None else (0, 0)
        if not alive and view.alive is not False:
            view.left, view.back, view.departures = where, None, view.departures + 1
        elif alive and view.alive is False and view.left is not None:
            view.back = where
        view.alive = alive

    def _env_restarted(self) -> None:
        """A new env serves new rounds: what the old one said, and the robots' old states, go."""
        self.world, self.last_step = None, None
        self.rounds.clear()
        self.rewards.clear()
        self.step_times.clear()
        self.round_reward_sum, self.round_steps = 0.0, 0
        for view in self.robots.values():
            view.state, view.reported, view.list_step = None, None, None

    def _robot(self, robot_id: int) -> RobotView:
        return self.robots.setdefault(robot_id, RobotView())

    def _apply(self, key: str, m: Message, t: float) -> None:
        if isinstance(m, StepEvent):
            if self.last_step is not None and (m.round != self.last_step.round or m.step == 0):
                self.round_reward_sum, self.round_steps = 0.0, 0
            self.last_step = m
            self.step_times.append(t)
            while self.step_times and self.step_times[0] < t - self.window:
                self.step_times.popleft()
            self.rewards.append(m.reward)
            self.round_reward_sum += m.reward
            self.round_steps += 1
        elif isinstance(m, RoundEvent):
            self.rounds.append(m)
        elif isinstance(m, WorldEvent):
            if self.world is not None and m.round != self.world.round:
                self.round_reward_sum, self.round_steps = 0.0, 0
            self.world = m
        elif isinstance(m, RobotState):
            view = self._robot(m.robot_id)
            view.state, view.last_seen = m, t
        elif isinstance(m, RobotStatus):
            self._presence(m.robot_id, m.alive)
        elif isinstance(m, StepReport):
            self._robot(m.robot_id).reported = (m.round, m.step)
        elif isinstance(m, ActionList):
            try:
                robot_id = int(key.removeprefix(self.keys.root + "/robot/").split("/", 1)[0])
            except ValueError:
                return
            self.lists_seen = True
            self._robot(robot_id).list_step = m.step
        elif isinstance(m, TraceBatch):
            for i, ok, latency in zip(m.calls, m.ok, m.latency_us):
                c = self._calls.setdefault((m.service, m.methods[i]), _Calls())
                c.recent.append((t, latency, ok))  # our clock: a remote host's may differ
                c.calls += 1
                c.errors += not ok

    # -- derived -----------------------------------------------------------------
    @property
    def box(self) -> tuple[float, float, float] | None:
        if self.last_step is not None and (self.world is None or self.last_step.round >= self.world.round):
            b = self.last_step.box
        elif self.world is not None:
            b = self.world.box
        else:
            return None
        return (b.x, b.y, b.theta)

    @property
    def goal(self) -> tuple[float, float] | None:
        g = self.world.goal if self.world is not None else self.last_step.goal if self.last_step else None
        return None if g is None else (g.x, g.y)

    @property
    def distance_to_goal(self) -> float | None:
        box, goal = self.box, self.goal
        return None if box is None or goal is None else math.hypot(box[0] - goal[0], box[1] - goal[1])

    @property
    def average_reward(self) -> float | None:
        """Average reward per step of the round in progress."""
        return self.round_reward_sum / self.round_steps if self.round_steps else None

    @property
    def steps_rate(self) -> float | None:
        """Steps per second over the last window (None before two steps, or once they stopped)."""
        times = [t for t in self.step_times if t >= self.now - self.window]
        if len(times) < 2:
            return 0.0 if self.last_step is not None else None
        return (len(times) - 1) / max(self.now - times[0], 1e-9)  # falls off while no step comes

    def rejoining(self, robot_id: int) -> bool:
        """Up again after it left, but not yet in the team: the env takes it back at the next round."""
        view = self.robots.get(robot_id)
        members = self.last_step.members if self.last_step is not None else ()
        return bool(view is not None and view.alive and view.left is not None and members
                    and robot_id not in members)

    def turn(self, robot_id: int) -> str | None:
        """Where the robot is in the step being played: ``acting`` (its turn: robot 0 after the
        event, a later one once its list came, every robot at once without lists), ``waiting``
        (for the list) or ``done`` (reported); None before any step."""
        view = self.robots.get(robot_id)
        if view is None or self.last_step is None:
            return None
        round_index, step = self.last_step.round, self.last_step.step + 1
        if self.world is not None and self.world.round > round_index:
            round_index, step = self.world.round, 0
        if view.reported == (round_index, step):
            return "done"
        if robot_id == 0 or not self.lists_seen or view.list_step == step:
            return "acting"
        return "waiting"

    @property
    def span(self) -> float:
        """The window rates are taken over: shorter while the monitor has seen less than one."""
        seen = self.now - self.started if self.started is not None else 0.0
        return max(min(self.window, seen), 1e-3)

    def calls(self) -> list[CallStats]:
        """Per service and method: rate over the window and latency percentiles, busiest first."""
        out = []
        horizon = self.now - self.window
        for (service, method), c in self._calls.items():
            while c.recent and c.recent[0][0] < horizon:
                c.recent.popleft()
            lat = sorted(x[1] for x in c.recent)
            rate = len(c.recent) / self.span
            out.append(CallStats(service, method, rate, percentile(lat, 50), percentile(lat, 90),
                                 percentile(lat, 99), c.errors, c.calls))
        return sorted(out, key=lambda s: (-s.rate, s.service, s.method))
