"""The observers as processes: ``sqkf monitor``, ``sqkf record`` and ``sqkf replay``.

Each opens a client session to the world's rendezvous and subscribes to everything
under ``sqkf/<world>/`` (publications: events, robot states, traces; RPC queries are not
visible to subscribers, which is what the services' traces are for). Zenoh callbacks
only queue or fold in what arrives; drawing and file writing happen on other threads.
"""

from __future__ import annotations

import queue
import threading
import time
from pathlib import Path
from typing import Callable, Sequence

from rich.console import Console
from rich.live import Live

from protocol.keys import Keys
from transport.mcap_log import read_log, replay
from observer.world_recorder import WorldRecorder
from observer.screen import screen
from observer.world_view import WorldView
from transport.base import Transport

__all__ = ["Tap", "run_monitor", "monitor_file", "view_of_recording", "run_record", "run_replay"]



class Tap:
    """Feeds a `WorldView` from a transport: all publications of a world and its liveliness."""

    def __init__(self, transport: Transport, view: WorldView) -> None:
        self.view = view
        self.lock = threading.Lock()
        keys = view.keys
        self._sub = transport.subscribe(keys.everything, self._sample)
        self._watch = transport.watch(keys.alive_all, self._alive)

    def _sample(self, key: str, payload: bytes) -> None:
        with self.lock:
            self.view.ingest(key, payload, time.time())

    def _alive(self, key: str, alive: bool) -> None:
        with self.lock:
            self.view.liveliness(key, alive, time.time())

    def close(self) -> None:
        self._sub.close()
        self._watch.close()


def run_monitor(transport: Transport, world: str, refresh: float, stop: threading.Event,
                console: Console | None = None, duration: float | None = None,
                announce: Callable[[str], None] = print) -> WorldView:
    """Show the live screen until ``stop`` is set (or ``duration`` s pass); returns the view."""
    view = WorldView(world)
    tap = Tap(transport, view)
    announce(f"MONITORING {view.keys.everything} (Ctrl-C to stop)")
    deadline = None if duration is None else time.monotonic() + duration
    try:
        with Live(console=console, refresh_per_second=refresh, screen=False, auto_refresh=False) as live:
            while not stop.wait(1.0 / refresh):
                with tap.lock:
                    live.update(screen(view, time.time(), width=live.console.width, height=live.console.height),
                                refresh=True)
                if deadline is not None and time.monotonic() > deadline:
                    break
    finally:
        tap.close()
    return view


def view_of_recording(path: Path, world: str, view: WorldView | None = None,
                      lock: threading.Lock | None = None, stop: threading.Event | None = None) -> WorldView:
    """Fold a whole recording into a view at its recorded times."""
    view = view or WorldView(world)
    for m in read_log(path):
        if stop is not None and stop.is_set():
            break
        if lock is None:
            view.ingest(m.key, m.payload, m.log_time_ns / 1e9)
        else:
            with lock:
                view.ingest(m.key, m.payload, m.log_time_ns / 1e9)
    return view


def monitor_file(path: Path, world: str, speed: float, refresh: float, stop: threading.Event,
                 console: Console | None = None) -> WorldView:
    """The monitor fed from a recording instead of the bus (``speed`` ≤ 0: all at once)."""
    view = WorldView(world)
    lock = threading.Lock()

    def feed(key: str, payload: bytes) -> None:
        with lock:
            view.ingest(key, payload, time.time())

    def play() -> None:
        if speed > 0:
            replay((m for m in read_log(path) if not stop.is_set()), feed, speed=speed)
        else:
            view_of_recording(path, world, view, lock, stop)

    worker = threading.Thread(target=play, name="monitor-file", daemon=True)
    worker.start()
    with Live(console=console, refresh_per_second=refresh, auto_refresh=False) as live:
        while worker.is_alive() and not stop.wait(1.0 / refresh):
            with lock:
                live.update(screen(view, width=live.console.width, height=live.console.height), refresh=True)
        worker.join()
        with lock:
            live.update(screen(view, width=live.console.width, height=live.console.height), refresh=True)
    return view


def run_record(transport: Transport, world: str, path: Path, stop: threading.Event, duration: float | None = None,
               announce: Callable[[str], None] = print, topics: Sequence[str] = ()) -> int:
    """Record every publication of ``world`` (or only those on ``topics``, key expressions)
    into ``path`` until stopped; returns the count."""
    keys = Keys(world)
    inbox: queue.SimpleQueue[tuple[str, bytes, int] | None] = queue.SimpleQueue()
    recorder = WorldRecorder(path, world)

    def write_all() -> None:
        while (item := inbox.get()) is not None:
            recorder.write(*item)

    writer = threading.Thread(target=write_all, name="mcap-writer")
    writer.start()
    patterns = list(topics) or [keys.everything]
    subs = [transport.subscribe(p, lambda k, p: inbox.put((k, p, time.time_ns()))) for p in patterns]
    announce(f"RECORDING {', '.join(patterns)} -> {path}")
    try:
        stop.wait(duration)
    finally:
        for sub in subs:
            sub.close()
        inbox.put(None)
        writer.join()
        recorder.close()
    return recorder.count


def run_replay(transport: Transport, path: Path, speed: float, world: str | None = None,
               wait_subscribers: float = 0.0, start: float = 0.0, loop: bool = False,
               stop: threading.Event | None = None) -> int:
    """Republish a recording from ``start`` s into it (again and again with ``loop``, until
    ``stop``); ``world`` moves it into another namespace (so a live system of the recorded
    world is not fed old events)."""
    messages = list(read_log(path))
    if messages:
        begin = messages[0].log_time_ns + int(start * 1e9)
        messages = [m for m in messages if m.log_time_ns >= begin]
    if not messages:
        return 0
    stop = stop or threading.Event()

    def rename(key: str) -> str:
        if world is None:
            return key
        parts = key.split("/", 2)
        return "/".join([parts[0], world, *parts[2:]]) if len(parts) == 3 and parts[0] == "sqkf" else key

    if wait_subscribers > 0 and not transport.wait_for_subscribers(rename(messages[0].key), wait_subscribers):
        raise TimeoutError(f"nobody subscribed to {rename(messages[0].key)} within {wait_subscribers:.0f} s")
    sent = 0
    while not stop.is_set():
        sent += replay((m for m in messages if not stop.is_set()), transport.publish, speed=speed, rename=rename,
                       sleep=stop.wait)
        if not loop:
            break
    return sent
