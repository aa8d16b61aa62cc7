"""A polite client as a process of its own: ``get_goal`` every 5 ms on its own session, each call
written as a line ``sent answered ok`` (CLOCK_MONOTONIC, seconds, comparable across processes)
to the file it is given, until SIGTERM. Apart from the test's process, its round trips measure
the env and the link, not the test's own work competing for one interpreter."""

from __future__ import annotations

import signal
import sys
import threading
import time

import zenoh

from protocol.codec import encode
from protocol.models import EMPTY
from transport.zenoh_session import make_config


def main(endpoint: str, key: str, out: str) -> int:
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    session = zenoh.open(make_config("client", connect=[endpoint]))
    try:
        with open(out, "w", buffering=1) as f:
            while not stop.is_set():
                sent = time.monotonic()
                replies = list(session.get(key, payload=encode(EMPTY), timeout=5))
                ok = bool(replies) and replies[0].ok is not None
                f.write(f"{sent:.6f} {time.monotonic():.6f} {int(ok)}\n")
                stop.wait(0.005)
    finally:
        session.close()
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:4]))
