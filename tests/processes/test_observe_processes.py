"""The observers as real processes on a real Zenoh bus (issue #4): record a distributed
run, replay it into another recorder byte for byte, see malformed traffic as an error
row, and run the monitor in a real terminal (tmux)."""

from __future__ import annotations

import re
import shutil
import signal
import subprocess
import sys
from collections import defaultdict

import pytest

from protocol.keys import Keys
from protocol.models import StepEvent
from protocol.codec import decode
from observer.live import Tap
from transport.mcap_log import read_log
from observer.screen import screen
from observer.world_view import WorldView
from recorded import WORLD
from readers import rendered_text
from waiting import wait_until


def cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "sqkf", *args]


def start_router() -> tuple[subprocess.Popen[str], str]:
    proc = subprocess.Popen(cli("router", "--listen", "tcp/127.0.0.1:0"), stdout=subprocess.PIPE, text=True)
    line = proc.stdout.readline() if proc.stdout else ""
    assert line.startswith("READY"), line
    return proc, next(loc for loc in line.split()[1:] if loc.startswith("tcp/"))


def stop(proc: subprocess.Popen[str], sig: int = signal.SIGTERM) -> int:
    if proc.poll() is None:
        proc.send_signal(sig)
    code = proc.wait(30)
    if proc.stdout:
        proc.stdout.close()
    return code


def by_key(path) -> dict[str, list[bytes]]:
    out: dict[str, list[bytes]] = defaultdict(list)
    for m in read_log(path):
        out[m.key].append(m.payload)
    return dict(out)


def test_record_replay_record_round_trips_byte_identical_payloads(local_system, tmp_path):
    """A distributed SQKF round (§6.3) recorded by `sqkf record`, replayed by `sqkf replay`
    and recorded again: the same payloads on the same keys in the same order."""
    first, second = tmp_path / "first.mcap", tmp_path / "second.mcap"
    with local_system(3, rounds=1, max_steps=30, connect_session=False, observers=[["record", str(first)]]) as system:
        assert system.wait_robots(120) == [0, 0, 0]
        assert system.stop_observers() == [130]  # 128 + SIGINT: finished its file and stopped
        env_steps = len(system.events("StepEvent"))
    recorded = by_key(first)
    events_key = f"sqkf/{system.keys.world}/env/events"
    steps = [decode(p, StepEvent) for p in recorded[events_key] if b"StepEvent" in p]
    assert len(steps) == env_steps == 30  # the recorder missed nothing the env published

    router, endpoint = start_router()
    try:
        recorder = subprocess.Popen(cli("record", str(second), "--world", system.keys.world, "--connect", endpoint),
                                    stdout=subprocess.PIPE, text=True)
        assert recorder.stdout is not None and recorder.stdout.readline().startswith("RECORDING")
        replayer = subprocess.run(cli("replay", str(first), "--connect", endpoint, "--speed", "0",
                                      "--wait-subscribers", "30"), capture_output=True, text=True, timeout=120)
        assert replayer.returncode == 0, replayer.stdout + replayer.stderr
        assert stop(recorder, signal.SIGINT) == 130  # 128 + SIGINT, its file finished
    finally:
        stop(router)
    assert by_key(second) == recorded


def test_a_malformed_message_on_the_bus_shows_as_an_error_row(tmp_path):
    """Undecodable traffic from another process is reported by the monitor's view, which keeps running."""
    router, endpoint = start_router()
    script = (
        "import sys, time, zenoh\n"
        "from transport.zenoh_session import make_config\n"
        "s = zenoh.open(make_config('client', connect=[sys.argv[1]]))\n"
        "try:\n"
        "    while True:\n"
        "        s.put(sys.argv[2], b'\\xc1 not a message'); time.sleep(0.05)\n"
        "finally:\n"
        "    s.close()\n")
    keys = Keys("badworld")
    bad = subprocess.Popen([sys.executable, "-c", script, endpoint, keys.env_events])
    from transport.zenoh_session import ZenohTransport  # the session opens after every process has started

    transport = ZenohTransport.open("client", connect=[endpoint])
    try:
        view = WorldView("badworld")
        tap = Tap(transport, view)
        assert wait_until(lambda: view.error_count >= 3, 30)
        with tap.lock:
            text = rendered_text(screen(view))
        tap.close()
    finally:
        transport.close()
        stop(bad)
        stop(router)
    assert "undecodable messages" in text and "payload is not msgpack" in text
    assert "env/events" in text


@pytest.mark.skipif(shutil.which("tmux") is None, reason="tmux is not installed")
def test_the_monitor_draws_in_a_real_terminal(recording_path):
    """`sqkf monitor` in a tmux pane (a real terminal): its screen appears and updates."""
    session = f"sqkf-monitor-test-{abs(hash(str(recording_path))) % 10**6}"
    # the screen's size as a terminal announces it to programs (rich reads COLUMNS and LINES): a tmux
    # server may start the pane at its default 80 × 24 and resize it only later, and at 80 × 24 the
    # calls table has no room
    command = " ".join(["env", "COLUMNS=150", "LINES=80", sys.executable, "-m", "sqkf", "monitor", "--from",
                        str(recording_path), "--world", WORLD, "--speed", "0.5", "--refresh", "4", ";", "sleep", "120"])
    subprocess.run(["tmux", "new-session", "-d", "-s", session, "-x", "150", "-y", "80", command], check=True)
    subprocess.run(["tmux", "resize-window", "-t", session, "-x", "150", "-y", "80"], capture_output=True)

    def pane() -> str:
        return subprocess.run(["tmux", "capture-pane", "-p", "-t", session], capture_output=True,
                              text=True).stdout

    try:
        assert wait_until(lambda: "RPC calls" in pane() and "robots" in pane(), 60), pane()
        assert wait_until(lambda: "report_step" in pane() and "env/events" in pane(), 30), pane()
        # the recording's 2 rounds (0 and 1) end it: every robot leaves after its last, so no round 2 starts
        assert wait_until(lambda: re.search(r"round / step\s+1 / \d+", pane()) is not None, 60), pane()
        assert "map (y up" in pane()
    finally:
        subprocess.run(["tmux", "kill-session", "-t", session], capture_output=True)
