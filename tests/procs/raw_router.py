"""A plain zenoh-python router with one queryable and no code of ours: the baseline that the
env's memory under large payloads is measured against. Prints ``READY``; ends on SIGTERM."""

from __future__ import annotations

import signal
import sys
import threading

import zenoh

from transport.zenoh_session import make_config

stop = threading.Event()
signal.signal(signal.SIGTERM, lambda *_: stop.set())
session = zenoh.open(make_config("router", listen=[sys.argv[1]]))
queryable = session.declare_queryable(sys.argv[2], lambda q: q.reply(sys.argv[2], b""))
print("READY", flush=True)
stop.wait()
queryable.undeclare()
session.close()
