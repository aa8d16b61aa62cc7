"""A subscriber's CPU per message on Zenoh's own thread, with the thread's Python state kept
from one callback to the next (`transport.thread_state`) and without, alternated in one run
(issue #28). The listener is a robot's: a client whose callback hands each message to an
executor that runs it where it lands. A hub (a router process) publishes one message a
millisecond, about a robot's step rate; the listener process reports its own CPU per message
(what the kept state saves: a thread state and its frame stack, mapped and unmapped, per message).

    python benchmarks/bench_thread_state.py [--messages 5000] [--pairs 5]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import machine  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
KEY = "bench/thread_state"

HUB = r"""
import sys, time
from transport.zenoh_session import ZenohTransport
t = ZenohTransport.open("router", listen=["tcp/127.0.0.1:0"], admin=True)
print(next(loc for loc in t.router_locators() if loc.startswith("tcp/")), flush=True)
n, key = int(sys.argv[1]), sys.argv[2]
t.wait_for_subscribers(key, 30)
time.sleep(0.5)
for i in range(n + 200):  # the first 200 warm the listener up
    t.publish(key, i.to_bytes(4, "little") * 15)
    time.sleep(0.001)  # a robot's step apart: each message finds the listener idle, as a step does
sys.stdin.read()  # until the listener is done
t.close()
"""

LISTENER = r"""
import sys, threading, time
import transport.zenoh_session as zs
from transport.executor import Executor
if sys.argv[3] == "dropped":  # zenoh-python's own way: a thread state made and dropped per callback
    zs.kept_on_its_thread = lambda fn: fn
n, key = int(sys.argv[1]), sys.argv[2]
t = zs.ZenohTransport.open("client", connect=[sys.argv[4]])
got, marks, done = [0], {}, threading.Event()
def on(_key, payload):
    got[0] += 1
    if got[0] == 200:
        marks["start"] = time.process_time()
    elif got[0] == n + 200:
        marks["end"] = time.process_time()
        done.set()
t.subscribe(key, on, Executor("bench", where_it_lands=True))
if not done.wait(120):
    sys.exit(f"listener: {got[0]} of {n + 200} messages")
print((marks["end"] - marks["start"]) / n * 1e6, flush=True)
t.close()
"""


def one_run(variant: str, messages: int) -> float:
    """CPU µs per message of a listener with its thread state ``kept`` or ``dropped``."""
    hub = subprocess.Popen([sys.executable, "-c", HUB, str(messages), KEY], cwd=ROOT, stdin=subprocess.PIPE,
                           stdout=subprocess.PIPE, text=True)
    try:
        assert hub.stdout is not None and hub.stdin is not None
        endpoint = hub.stdout.readline().strip()
        out = subprocess.run([sys.executable, "-c", LISTENER, str(messages), KEY, variant, endpoint], cwd=ROOT,
                             capture_output=True, text=True, timeout=300)
        if out.returncode:
            raise RuntimeError(f"listener ({variant}): {out.stderr.strip()}")
        hub.stdin.close()
        hub.wait(30)
        return float(out.stdout.strip())
    finally:
        if hub.poll() is None:
            hub.kill()


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--messages", type=int, default=5000)
    ap.add_argument("--pairs", type=int, default=5, help="alternations of the two variants")
    args = ap.parse_args()
    print(f"machine: {machine()}")
    runs: dict[str, list[float]] = {"dropped": [], "kept": []}
    for pair in range(args.pairs):
        for variant in runs:
            runs[variant].append(one_run(variant, args.messages))
        print(f"pair {pair + 1}: dropped {runs['dropped'][-1]:.1f} µs, kept {runs['kept'][-1]:.1f} µs per message")
    dropped, kept = (statistics.median(runs[v]) for v in ("dropped", "kept"))
    print(f"\nlistener CPU per message, median of {args.pairs}: thread state dropped per callback {dropped:.1f} µs "
          f"(zenoh-python's own), kept {kept:.1f} µs: {dropped - kept:.1f} µs saved per message")


if __name__ == "__main__":
    main()
