"""RPC round trip across two processes on loopback for getPose and receiveRobotActionList,
beside raw zenoh-python get/queryable measured in the same run; then distributed steps/s
of the SQKF sequential protocol with each robot its own process (issue #3, Performance).

    python benchmarks/bench_rpc.py [--calls 3000] [--robots 3,10,20]
"""

from __future__ import annotations

from sqkf.threads import single_thread_blas

single_thread_blas()  # before numpy loads

import argparse  # noqa: E402
import socket  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import machine  # noqa: E402

SERVER = r"""
import sys, threading, signal
from protocol.interfaces import ROBOT_INTERFACE
from protocol.keys import Keys
from transport.rpc import RobotClient, serve_interface
from transport.zenoh_session import ZenohTransport
from robot_agent.agent import RobotAgent, RobotServer
from learning.learners import LearnerConfig, make_learner

stop = threading.Event()
signal.signal(signal.SIGTERM, lambda *_: stop.set())
t = ZenohTransport.open("client", connect=[sys.argv[1]])
keys = Keys("bench")
agent = RobotAgent(1, make_learner(LearnerConfig(kind="sqkf"), 1, 7), t, keys, 3)  # the real robot server
serve_interface(t, ROBOT_INTERFACE, RobotServer(agent), lambda m: keys.robot_rpc(1, m))
t.session.declare_queryable("bench/raw", lambda q: q.reply("bench/raw", q.payload.to_bytes() if q.payload else b""))
t.declare_token("bench/alive/server")
stop.wait()
t.close()
"""


def percentiles(samples: list[float]) -> tuple[float, float]:
    s = sorted(samples)
    return statistics.median(s) * 1e6, s[int(0.99 * (len(s) - 1))] * 1e6


def rpc_figures(calls: int) -> None:
    from protocol.keys import Keys
    from protocol.models import ActionList
    from transport.rpc import RobotClient
    from transport.zenoh_session import ZenohTransport

    with socket.socket() as sock:  # a free port; the server is spawned before any session exists here
        sock.bind(("127.0.0.1", 0))
        endpoint = f"tcp/127.0.0.1:{sock.getsockname()[1]}"
    server = subprocess.Popen([sys.executable, "-c", SERVER, endpoint])
    hub = ZenohTransport.open("router", listen=[endpoint])
    try:
        watch = hub.watch("bench/alive/**")
        assert watch.wait_for(lambda a: bool(a), 30), "server did not start"
        keys = Keys("bench")
        client = RobotClient(hub, lambda m: keys.robot_rpc(1, m), timeout=2.0)
        # requests are built before the timed call, as the raw payload is: the layer's cost is
        # encoding, dispatch, validation at both ends and decoding, not the caller's own message
        payload = b"x" * 64
        action_list = ActionList(actions=(0, 3), is_initial_action=False, step=7)
        cases = {
            # raw: the reply's bytes in hand, as any caller needs them
            "raw zenoh get/queryable (64-byte payload)": lambda: [
                r.ok.payload.to_bytes() for r in hub.session.get("bench/raw", payload=payload, timeout=2.0)],
            "getPose (typed RPC)": lambda: client.get_pose(),
            "receiveRobotActionList (typed RPC)": lambda: client.receive_robot_action_list(action_list),
        }
        for fn in cases.values():
            for _ in range(200):
                fn()
        samples: dict[str, list[float]] = {name: [] for name in cases}
        for _ in range(calls):  # round-robin, so drift in the machine's load hits every case alike
            for name, fn in cases.items():
                t0 = time.perf_counter()
                fn()
                samples[name].append(time.perf_counter() - t0)
        results = {name: percentiles(v) for name, v in samples.items()}
        raw = results["raw zenoh get/queryable (64-byte payload)"][0]
        for name, (med, p99) in results.items():
            print(f"{name:<45} median {med:7.0f} µs   p99 {p99:7.0f} µs   ({med / raw - 1:+.0%} vs raw)")
    finally:
        server.terminate()
        server.wait(10)
        hub.close()




def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--calls", type=int, default=3000)
    ap.add_argument("--robots", default="3,10,20")
    ap.add_argument("--steps", type=int, default=500, help="step cap per round")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--warmup", type=int, default=50, help="first steps left out (compilation, start-up)")
    args = ap.parse_args()
    print(f"machine: {machine()}")
    rpc_figures(args.calls)
    from distributed import steps_per_second

    for n in [int(x) for x in args.robots.split(",")]:
        learner = "sqkf" if n <= 6 else "independent"
        rate, measured = steps_per_second(n, learner, args.rounds, args.steps, args.warmup)
        print(f"{n:>2} robots ({learner}, each its own process): {rate:6.0f} steps/s over {measured} steps "
              f"(after {args.warmup} warm-up steps)")


if __name__ == "__main__":
    main()
