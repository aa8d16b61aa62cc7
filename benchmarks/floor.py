"""The floor of one step, measured with raw zenoh-python in separate processes (the same
runtime setting as ours): the one-way latency of the two kinds of hop a step's messages take,
client → router (a robot to the env) and client → router → client (one robot to the next
through the env), and the steps per second of a ring that sends exactly a sequential step's
messages with no application code at all (the transport's ceiling for our protocol), with the
CPU all of its processes spend per step (the transport's own floor under our CPU per step)."""

from __future__ import annotations

import socket
import statistics
import subprocess
import sys
import time
from typing import NamedTuple

from distributed import cpu_seconds

__all__ = ["one_way_latencies", "Ring", "ring_steps_per_second", "step_floor_us", "agents_without_transport"]

# a client that echoes every ping back on the pong key: what a robot's subscription does, minus the robot
ECHO = r"""
import os, signal, sys, threading
sys.path[:0] = [sys.argv[2]]
from transport.zenoh_session import make_config
import zenoh
stop = threading.Event()
signal.signal(signal.SIGTERM, lambda *_: stop.set())
with zenoh.open(make_config("client", connect=[sys.argv[1]])) as s:
    pub = s.declare_publisher("floor/pong", congestion_control=zenoh.CongestionControl.BLOCK)
    sub = s.declare_subscriber("floor/ping/peer", lambda smp: pub.put(smp.payload))
    token = s.liveliness().declare_token("floor/alive/echo")
    stop.wait()
"""

PINGER = r"""
import sys, threading, time, statistics
sys.path[:0] = [sys.argv[2]]
from transport.zenoh_session import make_config
import zenoh
n = int(sys.argv[3])
with zenoh.open(make_config("client", connect=[sys.argv[1]])) as s:
    got = threading.Event()
    sub = s.declare_subscriber("floor/pong", lambda smp: got.set())
    for target in ("router", "peer"):
        pub = s.declare_publisher(f"floor/ping/{target}", congestion_control=zenoh.CongestionControl.BLOCK)
        time.sleep(0.3)
        rtts = []
        for i in range(n + 200):
            got.clear()
            t0 = time.perf_counter()
            pub.put(b"x" * 40)
            if not got.wait(2.0):
                continue
            if i >= 200:
                rtts.append(time.perf_counter() - t0)
        print(target, statistics.median(rtts) * 1e6, flush=True)
"""


# one robot of the ring: on the step event (robot 0) or the list (the others) it hands the list
# on and reports to the env, as our robots do; every robot also receives the event. With
# hand-off, the callback gives the message to a robot thread that sends, as the thesis's robot
# thread is woken by its server (becomeWaiting / awakeMe) and ours by its inbox
RING_ROBOT = r"""
import queue, signal, sys, threading
sys.path[:0] = [sys.argv[2]]
from transport.zenoh_session import make_config
import zenoh
i, n, mode, hand_off, contract = int(sys.argv[3]), int(sys.argv[4]), sys.argv[5], sys.argv[6] == "1", sys.argv[7] == "1"
work = sys.argv[8] == "1"
stop = threading.Event()
signal.signal(signal.SIGTERM, lambda *_: stop.set())
cfg = make_config(mode, connect=[sys.argv[1]], listen=["tcp/127.0.0.1:0"] if mode == "peer" else [])
block = zenoh.CongestionControl.BLOCK
sequential = n <= 6
if contract:  # each arrival validated as our robots validate it, each message packed as they pack it
    from protocol.codec import decode, pack
    from protocol.models import ActionList, StepEvent, StepReport

    if work:  # and the step's own work, as a robot process does it: perceive, learn, choose
        import random
        from learning.learners import LearnerConfig, make_team
        from robot_model.perception import state_of
        learner = make_team(LearnerConfig(kind="independent", n_robots=n), seed=1, kernels="plain")[i]
        rnd = random.Random(i)  # a layout's worth of obstacles to perceive (the robot reads them once a round)
        obstacles = [(rnd.uniform(0, 800), rnd.uniform(0, 600), rnd.uniform(10, 35)) for _ in range(8)]
        last = [None]

    def chosen(ev):
        if not work:
            return i % 6
        s2 = state_of((ev.box.x, ev.box.y, ev.box.theta), (ev.goal.x, ev.goal.y), obstacles, 72.0)
        if last[0] is not None:
            learner.learn(last[0], ev.actions, ev.reward, s2, ev.reached)
        last[0] = s2
        return learner.select(s2)

    def handed(payload):
        if i == 0 or not sequential:
            ev = decode(payload, StepEvent)
            step, actions, action = ev.step, (), chosen(ev)
        else:
            got = decode(payload, ActionList)
            step, actions, action = got.step, got.actions, i % 6
        actions = actions + (action,)
        return (pack(ActionList, {"actions": actions, "is_initial_action": i == 0, "step": step, "round": 0}),
                pack(StepReport, {"robot_id": i, "action": action, "round": 0, "step": step}))
with zenoh.open(cfg) as s:
    report = s.declare_publisher(f"ring/report/{i}", congestion_control=block)
    hand_on = s.declare_publisher(f"ring/list/{i + 1}", congestion_control=block) if i < n - 1 else None

    def send(payload):
        listed, reported = handed(payload) if contract else (payload, payload)
        if hand_on is not None and sequential:
            hand_on.put(listed)
        report.put(reported)

    inbox = queue.SimpleQueue()
    act = ((lambda sample: inbox.put(sample.payload.to_bytes())) if hand_off
           else (lambda sample: send(sample.payload.to_bytes())) if contract else (lambda sample: send(sample.payload)))
    on_event = s.declare_subscriber("ring/event", act if i == 0 or not sequential else (lambda _s: None))
    on_list = s.declare_subscriber(f"ring/list/{i}", act) if i > 0 and sequential else None
    token = s.liveliness().declare_token(f"ring/alive/{i}")
    while not stop.is_set():
        try:
            send(inbox.get(timeout=0.25))
        except queue.Empty:
            pass
"""


def _contract_event(n: int, step: int) -> bytes:
    """A step event as the env packs one, for the ring's hub."""
    from protocol.codec import pack
    from protocol.models import StepEvent

    return pack(StepEvent, {"round": 0, "step": step, "actions": tuple(i % 6 for i in range(n)), "reward": 0.5,
                            "r_distance": 0.2, "r_rotation": 0.0, "r_obstacle": 0.25,
                            "box": {"x": 400.0, "y": 300.0, "theta": 0.1}, "goal": {"x": 700.0, "y": 150.0},
                            "moved": True, "reached": False, "done": False, "world_version": 0,
                            "members": tuple(range(n))})


class _WorldStep:
    """The work ring's hub: the kinematic world stepped on the robots' actions, and each step's
    event logged as a JSON line before it is packed, as the env does (none of its bookkeeping)."""

    def __init__(self, n: int) -> None:
        import json
        import tempfile

        from protocol.codec import pack
        from protocol.models import StepEvent
        from world.config import WorldConfig
        from world.kinematic import World

        self.world = World(WorldConfig(max_steps=500, n_robots=n))
        self.world.seed_rounds(1)
        self.world.reset()
        self.actions = [0] * n
        self.step = 0
        self._dumps = json.dumps
        self._pack = lambda fields: pack(StepEvent, fields)  # imported once, not at every step
        self._log = tempfile.TemporaryFile("w+", encoding="utf-8")

    def __call__(self) -> bytes:
        w, result = self.world, self.world.step(self.actions)
        x, y, a = w.pose.tolist()
        fields = {"round": w.round_index, "step": self.step, "actions": tuple(self.actions), "reward": result.reward,
                  "r_distance": result.r_distance, "r_rotation": result.r_rotation, "r_obstacle": result.r_obstacle,
                  "box": {"x": x, "y": y, "theta": a},
                  "goal": {"x": float(w.goal[0]), "y": float(w.goal[1])}, "moved": result.moved,
                  "reached": result.reached, "done": result.done, "world_version": 0,
                  "members": tuple(range(len(self.actions)))}
        self._log.write(self._dumps({"t": time.time(), "schema": "StepEvent", "data": fields}) + "\n")
        self._log.flush()
        self.step += 1
        if result.done:
            w.reset()
            self.step = 0
        return self._pack(fields)

    def close(self) -> None:
        self._log.close()


class Ring(NamedTuple):
    rate: float  # steps/s
    cpu_us: float  # CPU per step of every process of the ring (the env's hub and each robot), µs
    robot_cpu_us: float = float("nan")  # of a robot (the median), µs


def ring_steps_per_second(n: int, mode: str, root: str, seconds: float = 4.0, hand_off: bool = False,
                          contract: bool = False, work: bool = False) -> Ring:
    """Steps/s and CPU per step of the bare message pattern of our step with ``n`` robots in ``mode`` (client:
    everything through the env's router; peer: robots also linked directly): the env publishes
    the step event, the list runs down the sequence (n ≤ 6; beyond, every robot answers the
    event at once), each robot reports, and the last report starts the next step. ``hand_off``:
    each robot (and, with ``contract``, the hub) works on its own thread, woken by the callback.
    ``contract``: every message is our wire model, packed by `protocol.codec.pack` and validated
    on arrival by `decode`, as issue #28 asks of every process: the least work a step of ours can do.
    ``work`` (with ``contract``, independent learners: more than six robots): and the step's own
    work besides, as our processes do it: each robot perceives the box, learns and chooses on the
    plain kernels; the hub steps the kinematic world and logs each event before it goes out, and
    nothing else (no executor, no barrier's bookkeeping, no membership): the floor of our
    processes' work, cold, in separate processes."""
    import queue
    import threading

    import zenoh

    from protocol.codec import decode
    from protocol.models import StepReport
    from transport.zenoh_session import make_config

    if work and (n <= 6 or not contract or hand_off):
        raise ValueError("work: the ring's own work is independent learners' (more than 6 robots), with the contract, "
                         "in the callback")
    endpoint = _free_endpoint()
    procs = [subprocess.Popen([sys.executable, "-c", RING_ROBOT, endpoint, root, str(i), str(n), mode,
                               "1" if hand_off else "0", "1" if contract else "0", "1" if work else "0"])
             for i in range(n)]
    world_step = _WorldStep(n) if work else None
    try:
        with zenoh.open(make_config("router", listen=[endpoint])) as hub:
            event = hub.declare_publisher("ring/event", congestion_control=zenoh.CongestionControl.BLOCK)
            alive = hub.liveliness().declare_subscriber("ring/alive/*", history=True)
            seen: set[str] = set()
            deadline = time.monotonic() + 60
            while len(seen) < n:
                sample = alive.try_recv()
                if sample is None:
                    if time.monotonic() > deadline:
                        raise RuntimeError(f"ring: {len(seen)} of {n} robots started")
                    time.sleep(0.05)
                    continue
                seen.add(str(sample.key_expr))
            time.sleep(1.0 + 0.1 * n)  # peer links form after the tokens
            lock, got, stamps, done = threading.Lock(), [0], [], threading.Event()
            inbox: queue.SimpleQueue[bytes | None] = queue.SimpleQueue()

            def step_event() -> bytes:
                if world_step is not None:
                    return world_step()
                return _contract_event(n, len(stamps)) if contract else b"e" * 60

            def on_report(payload: bytes | None) -> None:
                if payload is not None:
                    report = decode(payload, StepReport)
                    if world_step is not None:
                        world_step.actions[report.robot_id] = report.action
                with lock:
                    got[0] += 1
                    if got[0] == n:
                        got[0] = 0
                        stamps.append(time.perf_counter())
                        if not done.is_set():
                            event.put(step_event())

            def serve() -> None:
                while (payload := inbox.get()) is not None:
                    on_report(payload)

            if not contract:  # the bare pattern: the report's payload is not even copied out
                receive = lambda _smp: on_report(None)  # noqa: E731
            elif hand_off:
                threading.Thread(target=serve, daemon=True).start()
                receive = lambda smp: inbox.put(smp.payload.to_bytes())  # noqa: E731
            else:
                receive = lambda smp: on_report(smp.payload.to_bytes())  # noqa: E731
            reports = hub.declare_subscriber("ring/report/*", receive)
            event.put(step_event())
            time.sleep(seconds / 5)  # the warm-up the rate leaves out too
            at = len(stamps), time.process_time(), [cpu_seconds(p.pid) for p in procs]
            time.sleep(seconds * 4 / 5)
            end = len(stamps), time.process_time(), [cpu_seconds(p.pid) for p in procs]
            done.set()
            time.sleep(0.2)
            reports.undeclare()
            alive.undeclare()
            inbox.put(None)
    finally:
        _stop_all(procs)
        if world_step is not None:
            world_step.close()
    warm = stamps[len(stamps) // 5:]
    rate = (len(warm) - 1) / (warm[-1] - warm[0]) if len(warm) > 1 else 0.0
    steps = end[0] - at[0]
    if not steps:
        return Ring(rate, float("nan"))
    robots = [b - a for a, b in zip(at[2], end[2])]
    cpu = (end[1] - at[1]) + sum(robots)  # this process is the ring's hub alone
    return Ring(rate, cpu / steps * 1e6, statistics.median(robots) / steps * 1e6)


def agents_without_transport(n: int, rounds: int = 3, max_steps: int = 500,
                             kernels: str = "compiled") -> tuple[float, float]:
    """Our own work per step with no network at all: the env and ``n`` SQKF robots as threads of
    this process over the in-process transport, learning on ``kernels`` (a robot process's are
    ``plain``). (steps/s, CPU µs per step) after 50 steps."""
    from world.config import WorldConfig
    from env_service.runtime import EnvRuntime
    from world.kinematic import World
    from protocol.keys import Keys
    from transport.inprocess import InProcessTransport
    from robot_agent.agent import RobotAgent
    from sqkf.inprocess import play
    from learning.learners import LearnerConfig, make_team

    cfg = WorldConfig(max_steps=max_steps, n_robots=n)
    transport, keys = InProcessTransport(), Keys("alone")
    env = EnvRuntime(transport, keys, World(cfg), seed=1, trace=False)
    team = make_team(LearnerConfig(kind="sqkf" if n <= 6 else "independent", n_robots=n), seed=1,
                     kernels=kernels)
    agents = [RobotAgent(i, lr, transport, keys, n) for i, lr in enumerate(team)]
    stamps: list[tuple[float, float]] = []
    transport.subscribe(keys.env_events, lambda _k, p: stamps.append((time.perf_counter(), time.process_time()))
                        if b"StepEvent" in p else None)
    play(transport, keys, env, agents, rounds, timeout=600)
    (w0, c0), (w1, c1) = stamps[50], stamps[-1]
    steps = len(stamps) - 51
    return steps / (w1 - w0), (c1 - c0) / steps * 1e6


def _stop_all(procs: list[subprocess.Popen]) -> None:
    """SIGTERM, then a kill for any that has not closed its session within 30 s."""
    for p in procs:
        p.terminate()
    for p in procs:
        try:
            p.wait(30)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(10)


def step_floor_us(n: int, hops: dict[str, float]) -> float:
    """The one-way hops on a step's critical path times their latency: the step event to robot
    0, the list through the env to each next robot (n ≤ 6), the last robot's report to the env;
    beyond six robots, the event and the reports only."""
    direct, routed = hops["router"], hops["peer"]
    return 2 * direct + (n - 1) * routed if n <= 6 else 2 * direct


def _free_endpoint() -> str:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{sock.getsockname()[1]}"


def one_way_latencies(root: str, n: int = 2000) -> dict[str, float]:
    """Median one-way latency in µs (half the measured round trip) of a client → router hop
    (the router echoes) and of a client → router → client hop (another client echoes)."""
    import zenoh

    from transport.zenoh_session import make_config

    endpoint = _free_endpoint()
    echo = subprocess.Popen([sys.executable, "-c", ECHO, endpoint, root])  # before this process opens a session
    out: dict[str, float] = {}
    try:
        with zenoh.open(make_config("router", listen=[endpoint])) as hub:
            pub = hub.declare_publisher("floor/pong", congestion_control=zenoh.CongestionControl.BLOCK)
            sub = hub.declare_subscriber("floor/ping/router", lambda smp: pub.put(smp.payload))
            alive = hub.liveliness().declare_subscriber("floor/alive/**", history=True)
            deadline = time.monotonic() + 30
            while alive.try_recv() is None:
                if time.monotonic() > deadline:
                    raise RuntimeError("the echo client did not start")
                time.sleep(0.05)
            pinger = subprocess.run([sys.executable, "-c", PINGER, endpoint, root, str(n)], capture_output=True,
                                    text=True, timeout=300)
            for line in pinger.stdout.splitlines():
                target, rtt = line.split()
                out[target] = float(rtt) / 2
            sub.undeclare()
            alive.undeclare()
    finally:
        echo.terminate()
        echo.wait(10)
    if set(out) != {"router", "peer"}:
        raise RuntimeError(f"floor measurement incomplete: {pinger.stderr[-2000:]}")
    return out


if __name__ == "__main__":
    from pathlib import Path

    from sqkf.threads import single_thread_blas

    single_thread_blas()
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    root = str(Path(__file__).resolve().parent.parent)
    sys.path.insert(0, root)
    from machine import machine

    print(f"machine: {machine()}")
    figures = one_way_latencies(root)
    print(f"one-way, client → router: {figures['router']:.0f} µs; client → router → client: {figures['peer']:.0f} µs")
    for n in (3, 6):
        rings = {mode: ring_steps_per_second(n, mode, root) for mode in ("client", "peer")}
        rings["client, hand-off"] = ring_steps_per_second(n, "client", root, hand_off=True)
        rings["contract, hand-off"] = ring_steps_per_second(n, "client", root, hand_off=True, contract=True)
        alone, cpu = agents_without_transport(n)
        print(f"{n} robots: hops × latency {step_floor_us(n, figures):.0f} µs per step; rings "
              + ", ".join(f"{m} {r.rate:.0f} ({r.cpu_us:.0f} µs CPU)" for m, r in rings.items())
              + f" steps/s; our agents with no transport {alone:.0f} steps/s, {cpu:.0f} µs CPU per step")
