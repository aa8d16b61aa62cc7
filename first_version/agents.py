"""The first-version system's agents as processes over the runtime (thesis Fig 3.3): the
world agent (the vision agent's role: it reports the world state, and here also moves the
simulated box), the learning/evolution agent that decides each step's cooperation
strategy for the whole team, and one robot assistant agent per robot that forwards its
part to its robot and reports when it is done. The layered design lets the slow GA run
at its own pace: the assistants simply wait for the next command (§3.3.2.2).

    world → fv/state → learner → fv/strategy → assistants → fv/done/<id> → world …
"""

from __future__ import annotations

import math
import queue
import threading
import time
from typing import TypeVar

import numpy as np

from protocol.codec import DecodeError, decode, encode
from protocol.keys import Keys
from world.dynamics import pose_is_free
from first_version.vision_gate import VisionGate
from protocol.models import (Message, Obstacle, Point, Pose, PushCommand, RobotState, StrategyCommand, TransportState,
                             WorldEvent)
from transport.base import Transport
from first_version.ga import Individual
from first_version.strategy import SWEEP, Push
from first_version.system import FirstVersionWorld, LearningEvolutionAgent

M = TypeVar("M", bound=Message)

__all__ = ["WorldAgent", "LearnerAgent", "AssistantAgent", "to_command", "from_command"]


def to_command(step: int, action: Individual, source: str) -> StrategyCommand:
    if action == SWEEP:
        return StrategyCommand(step=step, sweep=True, source=source)
    assert not isinstance(action, str)
    return StrategyCommand(step=step, pushes=tuple(PushCommand(alpha=p.alpha, beta=p.beta, force=p.force)
                                                   for p in action), source=source)


def from_command(cmd: StrategyCommand) -> Individual:
    return SWEEP if cmd.sweep else tuple(Push(p.alpha, p.beta, p.force) for p in cmd.pushes)


def _state(world: FirstVersionWorld, step: int) -> TransportState:
    return TransportState(step=step, box=Pose(x=world.box[0], y=world.box[1], theta=world.box[2]),
                          goal=Point(x=world.goal[0], y=world.goal[1]),
                          obstacles=tuple(Obstacle(x=float(o[0]), y=float(o[1]), radius=float(o[2]), removable=bool(r))
                                          for o, r in zip(world.obstacles, world.removable)),
                          reached=world.distance <= world.tolerance)


class _Inbox:
    """Zenoh callbacks only queue; the agent's own thread does the work."""

    def __init__(self) -> None:
        self.q: queue.SimpleQueue[tuple[str, bytes]] = queue.SimpleQueue()

    def put(self, key: str, payload: bytes) -> None:
        self.q.put((key, payload))

    def take(self, model: type[M], timeout: float = 0.2) -> M | None:
        """The next message, decoded as ``model``; None after ``timeout`` or for a bad payload."""
        try:
            return decode(self.q.get(timeout=timeout)[1], model)
        except (queue.Empty, DecodeError):
            return None


class WorldAgent:
    def __init__(self, transport: Transport, keys: Keys, world: FirstVersionWorld, n_robots: int,
                 goal_switch: tuple[int, tuple[float, float]] | None = None, hold: float | None = None,
                 observed: bool = False, vision_timeout: float = 2.0) -> None:
        """``hold``: if no new command comes within this many seconds of a step's start, the
        robots keep executing the last one (§3.3.2.2: the slow GA need not keep the robots' pace)."""
        self.transport, self.keys, self.world, self.n = transport, keys, world, n_robots
        self.goal_switch, self.hold = goal_switch, hold
        self.step = 0
        self.reused = 0
        # observed: the vision agent is the world-state source; the box pose reported is the camera's
        self.vision = VisionGate(transport, keys) if observed else None
        self.vision_timeout, self.seen = vision_timeout, 0
        self.inbox = _Inbox()
        self._subs = [transport.subscribe(keys.strategy, self.inbox.put),
                      transport.subscribe(keys.assistant_done(), self.inbox.put)]

    def publish(self) -> None:
        self.transport.publish(self.keys.transport_state, encode(_state(self.world, self.step)))

    def _look(self) -> None:
        """Observed mode: show the synthetic camera the simulated box, take the pose it sees."""
        assert self.vision is not None
        w = self.world
        truth = WorldEvent(round=0, step=self.step, world_version=0, width=w.size[0], height=w.size[1],
                           box_length=2 * w.half[0], box_width=2 * w.half[1], detection_radius=0.0,
                           box=Pose(x=w.box[0], y=w.box[1], theta=w.box[2]), goal=Point(x=w.goal[0], y=w.goal[1]),
                           goal_tolerance=w.tolerance, obstacles=())
        self.transport.publish(self.keys.sim_truth, encode(truth))
        seen = self.vision.wait(0, self.step, self.vision_timeout)
        if seen is not None and pose_is_free(seen.x, seen.y, seen.theta, w.half[0], w.half[1], w.size[0], w.size[1],
                                             w.obstacles, np.ones(len(w.obstacles), dtype=np.bool_)):
            w.box = (seen.x, seen.y, seen.theta)  # a pose the box could really be in
            self.seen += 1

    def run(self, max_steps: int, stop: threading.Event, republish: float = 0.5) -> bool:
        """Until the goal (after any switch) is reached or ``max_steps``; True if reached."""
        command: StrategyCommand | None = None
        previous: StrategyCommand | None = None
        done: set[int] = set()
        if self.vision is not None:
            self._look()
        self.publish()
        last = started = time.monotonic()
        while not stop.is_set() and self.step < max_steps:
            wait = republish if self.hold is None or previous is None else min(republish, self.hold)
            try:
                key, payload = self.inbox.q.get(timeout=wait)
            except queue.Empty:
                if self.hold is not None and previous is not None and time.monotonic() - started >= self.hold:
                    command, done = previous, set(range(self.n))  # still executing the last strategy
                    self.reused += 1
                    key, payload = "", b""
                else:
                    self.publish()  # a lost message costs one republish, not the run
                    continue
            try:
                if key == self.keys.strategy:
                    msg = decode(payload, StrategyCommand)
                    if msg.step == self.step:
                        command = msg
                elif key:
                    st = decode(payload, RobotState)
                    if st.step == self.step:
                        done.add(st.robot_id)
            except DecodeError:
                continue
            if command is not None and len(done) >= self.n:
                self.world.apply(from_command(command))
                self.step += 1
                previous, command, done = command, None, set()
                started = time.monotonic()
                if self.goal_switch is not None and self.step == self.goal_switch[0]:
                    self.world.goal = self.goal_switch[1]
                if self.vision is not None:
                    self._look()
                self.publish()
                last = time.monotonic()
                switched = self.goal_switch is None or self.step >= self.goal_switch[0]
                if switched and self.world.distance <= self.world.tolerance:
                    return True
            elif time.monotonic() - last > republish:
                self.publish()
                last = time.monotonic()
        return False

    def close(self) -> None:
        for s in self._subs:
            s.close()
        if self.vision is not None:
            self.vision.close()


class LearnerAgent:
    def __init__(self, transport: Transport, keys: Keys, agent: LearningEvolutionAgent) -> None:
        self.transport, self.keys, self.agent = transport, keys, agent
        self.inbox = _Inbox()
        self.decided = 0
        self._last_command: StrategyCommand | None = None
        self._sub = transport.subscribe(keys.transport_state, self.inbox.put)

    def run(self, stop: threading.Event) -> int:
        last: tuple[int, tuple[int, int], int | None, float] | None = None  # step, state, index, distance
        answered = -1
        while not stop.is_set():
            msg = self.inbox.take(TransportState)
            if msg is None:
                continue
            world = FirstVersionWorld(box=(msg.box.x, msg.box.y, msg.box.theta), goal=(msg.goal.x, msg.goal.y),
                                      obstacles=np.array([[o.x, o.y, o.radius] for o in msg.obstacles]).reshape(-1, 3),
                                      removable=np.array([o.removable for o in msg.obstacles], dtype=bool))
            if last is not None and msg.step == last[0] + 1 and last[2] is not None:
                self.agent.learn(last[1], last[2], last[3], world)
            if msg.step == answered and self._last_command is not None:  # republished: the same decision again
                self.transport.publish(self.keys.strategy, encode(self._last_command))
                continue
            action, index = self.agent.decide(world)
            self._last_command = to_command(msg.step, action, self.agent.arbitrator.last)
            self.transport.publish(self.keys.strategy, encode(self._last_command))
            last, answered = (msg.step, self.agent.state(world), index, world.distance), msg.step
            self.decided += 1
        return self.decided

    def close(self) -> None:
        self._sub.close()


class AssistantAgent:
    """Forwards its robot's part of each strategy and reports it done (§3.3.1). A sim robot
    carries it out at once; a real one would drive to the push point first."""

    def __init__(self, transport: Transport, keys: Keys, robot_id: int) -> None:
        self.transport, self.keys, self.robot_id = transport, keys, robot_id
        self.inbox = _Inbox()
        self.executed = 0
        self._sub = transport.subscribe(keys.strategy, self.inbox.put)

    def run(self, stop: threading.Event) -> int:
        while not stop.is_set():
            cmd = self.inbox.take(StrategyCommand)
            if cmd is None:
                continue
            part = "sweep" if cmd.sweep else (cmd.pushes[self.robot_id] if self.robot_id < len(cmd.pushes) else None)
            angle = math.radians(part.alpha) if isinstance(part, PushCommand) else 0.0
            self.transport.publish(self.keys.assistant_done(self.robot_id), encode(RobotState(
                robot_id=self.robot_id, alive=True, sleeping=False, pose=Pose(x=math.cos(angle), y=math.sin(angle)),
                step=cmd.step)))
            self.executed += 1
        return self.executed

    def close(self) -> None:
        self._sub.close()
