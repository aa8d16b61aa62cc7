"""The observer sub-commands of ``sqkf``: monitor, record, replay, render (argument parsing;
the implementations are the other modules of `observer`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from transport.options import zenoh_opts

__all__ = ["add_observer_commands"]


def _session(args: argparse.Namespace):
    import os

    from protocol.keys import DEFAULT_CONNECT
    from transport.zenoh_session import ZenohTransport

    if getattr(args, "idle", False) and hasattr(os, "SCHED_IDLE"):
        os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))  # runs only on CPU nobody else wants
    elif getattr(args, "nice", 0):
        os.nice(args.nice)  # an observer yields the CPU to the system it watches

    connect = args.connect or [DEFAULT_CONNECT]
    print(f"waiting up to {args.wait:g} s for world {args.world!r} at {', '.join(connect)}", file=sys.stderr,
          flush=True)
    return ZenohTransport.open("client", connect=connect, config_file=args.zenoh_config, wait=args.wait)


def cmd_monitor(args: argparse.Namespace) -> int:
    from rich.console import Console

    from observer.live import monitor_file, run_monitor, view_of_recording
    from transport.signals import stop_on_signals
    from observer.screen import screen

    stop = stop_on_signals()
    console = Console()
    if args.from_file:
        from transport.mcap_log import read_metadata

        path = Path(args.from_file)
        world = read_metadata(path).get("world", args.world)  # the recorded world, whatever --world says
        if args.once:
            console.print(screen(view_of_recording(path, world), width=console.width))
        else:
            monitor_file(path, world, args.speed, args.refresh, stop, console)
        return 0
    transport = _session(args)
    try:
        run_monitor(transport, args.world, args.refresh, stop, console, duration=args.duration,
                    announce=lambda line: console.print(line, markup=False, highlight=False))
    finally:
        transport.close()
    return 0


def cmd_record(args: argparse.Namespace) -> int:
    from observer.live import run_record
    from transport.signals import stop_on_signals

    from observer.topics import topic_key

    stop = stop_on_signals()
    topics = [topic_key(args.world, t) for t in args.topics]
    transport = _session(args)
    try:
        n = run_record(transport, args.world, Path(args.file), stop, duration=args.duration,
                       announce=lambda line: print(line, flush=True), topics=topics)
    finally:
        transport.close()
    print(f"recorded {n} messages to {args.file}", flush=True)
    return 0


def cmd_replay(args: argparse.Namespace) -> int:
    from observer.live import run_replay
    from transport.mcap_log import recording
    from transport.signals import stop_on_signals

    recording(args.file)
    if args.start < 0:
        raise ValueError(f"--start {args.start:g}: seconds into the recording, must be >= 0")
    stop = stop_on_signals()
    transport = _session(args)
    try:
        n = run_replay(transport, Path(args.file), args.speed, world=args.into, wait_subscribers=args.wait_subscribers,
                       start=args.start, loop=args.loop, stop=stop)
    except TimeoutError as exc:
        print(f"replay: {exc}", flush=True)
        return 1
    finally:
        transport.close()
    print(f"replayed {n} messages from {args.file}", flush=True)
    return 0


def _echo(args: argparse.Namespace, transport, stop) -> None:
    import queue

    from observer.topics import echo_line, topic_key

    inbox: queue.SimpleQueue[tuple[str, bytes]] = queue.SimpleQueue()
    sub = transport.subscribe(topic_key(args.world, args.key), lambda k, p: inbox.put((k, p)))
    shown = 0
    try:
        while not stop.is_set() and (args.count is None or shown < args.count):
            try:
                key, payload = inbox.get(timeout=0.1)
            except queue.Empty:
                continue
            print(echo_line(key, payload), flush=True)
            shown += 1
    finally:
        sub.close()


def _hz(args: argparse.Namespace, transport, stop) -> None:
    import time
    from collections import deque

    from observer.topics import hz_figures, topic_key

    key = topic_key(args.world, args.key)
    arrivals: deque[tuple[float, int]] = deque(maxlen=args.window)
    sub = transport.subscribe(key, lambda _k, p: arrivals.append((time.monotonic(), len(p))))
    try:
        while not stop.wait(1.0):
            figures = hz_figures(list(arrivals))
            print(f"{key}: " + (figures.line() if figures else "no messages yet"), flush=True)
    finally:
        sub.close()


def _list(args: argparse.Namespace, transport, stop) -> None:
    import time

    from observer.topics import Tally
    from protocol.interfaces import ENV_INTERFACE, ROBOT_INTERFACE
    from protocol.keys import Keys

    keys, tally, t0 = Keys(args.world), Tally(), time.monotonic()
    sub = transport.subscribe(keys.everything, tally.add)
    tokens = transport.watch(keys.alive_all)
    stop.wait(args.listen)
    sub.close()
    alive = sorted(tokens.alive())
    tokens.close()
    print(f"publications in world {args.world!r} over {args.listen:g} s (key, schema, messages/s, KiB/s):")
    for key, schema, _n, rate, bw in tally.rows(time.monotonic() - t0):
        print(f"  {key}  {schema}  {rate:.1f}/s  {bw / 1024:.1f} KiB/s")
    if not tally.counts:
        print("  (none: is anything running in this world?)")
    print("live services (liveliness tokens):")
    for token in alive:
        print(f"  {token}")
    services = [keys.env_rpc(m.name) for m in ENV_INTERFACE.methods] if keys.alive("env") in alive else []
    robots = sorted(int(t.rsplit("/", 1)[1]) for t in alive if t.startswith(keys.alive("robot") + "/"))
    services += [keys.robot_rpc(r, m.name) for r in robots for m in ROBOT_INTERFACE.methods]
    print(f"RPC services (queries; {len(services)}):")
    for service in services:
        print(f"  {service}")


def cmd_topic(args: argparse.Namespace) -> int:
    from transport.signals import stop_on_signals

    stop = stop_on_signals()
    transport = _session(args)
    try:
        {"list": _list, "echo": _echo, "hz": _hz}[args.verb](args, transport, stop)
    finally:
        transport.close()
    return 0


def cmd_info(args: argparse.Namespace) -> int:
    import datetime

    from observer.topics import recording_info

    info = recording_info(args.file)
    began = datetime.datetime.fromtimestamp(info.start_ns / 1e9, datetime.UTC).isoformat(timespec="seconds")
    print(f"file:      {info.path} ({info.path.stat().st_size / 1024:.0f} KiB)")
    print(f"world:     {info.world}")
    print(f"duration:  {info.duration:.1f} s, from {began}")
    print(f"messages:  {info.messages}")
    print(f"rounds:    {info.rounds} ended ({info.reached} reached the goal), {info.steps} steps")
    print("topics (messages, schema):")
    width = max((len(k) for k, _, _ in info.per_key), default=0)
    for key, schema, n in info.per_key:
        print(f"  {key:<{width}}  {n:>7}  {schema}")
    return 0


def cmd_render(args: argparse.Namespace) -> int:
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from observer.render import frames_of, round_from_log, write_round
    from transport.mcap_log import read_log

    rec = round_from_log(read_log(args.file), args.round)
    total = frames_of(rec, args.out, args.fps, args.max_frames)
    with Progress(TextColumn(f"rendering {Path(args.out).name}"), BarColumn(), MofNCompleteColumn(),
                  TimeElapsedColumn(), transient=True, disable=total == 0) as bar:
        task = bar.add_task("frames", total=total)
        out = write_round(rec, args.out, fps=args.fps, max_frames=args.max_frames,
                          progress=lambda n: bar.advance(task, n))
    print(f"round {rec.round} ({len(rec.steps)} steps) -> {out}", flush=True)
    return 0


def _port_free(host: str, port: int) -> None:
    import socket

    if port == 0:
        return
    with socket.socket() as sock:
        try:
            sock.bind((host, port))
        except OSError as exc:
            raise OSError(f"bridge: cannot serve on {host}:{port} ({exc.strerror}); choose another --port "
                          "(0: any free one)") from None


def cmd_bridge_foxglove(args: argparse.Namespace) -> int:
    from observer.foxglove_bridge import FoxgloveBridge
    from transport.signals import stop_on_signals

    _port_free(args.host, args.port)  # before waiting for the env: a taken port is said at once
    stop = stop_on_signals()
    transport = _session(args)
    try:
        bridge = FoxgloveBridge(transport, args.world, host=args.host, port=args.port)
    except Exception as exc:  # the SDK raises its own error type for a port in use
        transport.close()
        print(f"bridge: cannot serve on {args.host}:{args.port}: {exc}", file=sys.stderr, flush=True)
        return 2
    print(f"BRIDGING world {args.world!r} to Foxglove at {bridge.url} (Open connection > Foxglove WebSocket; "
          f"Ctrl-C to stop)", flush=True)
    try:
        stop.wait(args.duration)
    finally:
        bridge.close()
        transport.close()
    print(f"bridged {bridge.forwarded} messages", flush=True)
    return 0


def add_observer_commands(sub: argparse._SubParsersAction) -> None:
    mo = sub.add_parser("monitor", help="live console view of a world's traffic, robots, box and RPC latencies")
    zenoh_opts(mo)
    mo.add_argument("--wait", type=float, default=60.0,
                    help="seconds to wait for the env's router to answer (default: %(default)s)")
    mo.add_argument("--refresh", type=float, default=2.0, help="screen updates per second")
    mo.add_argument("--duration", type=float, help="stop after this many seconds")
    mo.add_argument("--from", dest="from_file", help="watch a recording (.mcap) instead of the bus")
    mo.add_argument("--speed", type=float, default=1.0, help="with --from: replay speed (0: all at once)")
    mo.add_argument("--once", action="store_true", help="with --from: print the final screen once and exit")
    mo.add_argument("--nice", type=int, default=10, help="scheduling niceness increment (0: none)")
    mo.add_argument("--idle", action="store_true", help="Linux SCHED_IDLE: run only on otherwise idle CPU")
    mo.set_defaults(func=cmd_monitor)

    rec = sub.add_parser("record", help="record every publication of a world to an MCAP file")
    zenoh_opts(rec)
    rec.add_argument("--wait", type=float, default=60.0,
                    help="seconds to wait for the env's router to answer (default: %(default)s)")
    rec.add_argument("file", help="output .mcap file")
    rec.add_argument("--topics", action="append", default=[], metavar="PATTERN",
                     help="record only keys matching PATTERN (a Zenoh key expression under the world, e.g. "
                          "'env/events' or 'robot/*/state'; repeatable; default: everything)")
    rec.add_argument("--duration", type=float, help="stop after this many seconds (default: until Ctrl-C)")
    rec.add_argument("--nice", type=int, default=10, help="scheduling niceness increment (0: none)")
    rec.add_argument("--idle", action="store_true", help="Linux SCHED_IDLE: run only on otherwise idle CPU")
    rec.set_defaults(func=cmd_record)

    rp = sub.add_parser("replay", help="republish a recording")
    zenoh_opts(rp)
    rp.add_argument("--wait", type=float, default=60.0,
                    help="seconds to wait for the env's router to answer (default: %(default)s)")
    rp.add_argument("file", help="an .mcap recording")
    rp.add_argument("--speed", type=float, default=1.0, help="1: as recorded, 10: ten times faster, 0: no pauses")
    rp.add_argument("--into", help="republish under this world name instead of the recorded one")
    rp.add_argument("--wait-subscribers", type=float, default=0.0,
                    help="first wait up to this many seconds for a subscriber (e.g. a recorder)")
    rp.add_argument("--start", type=float, default=0.0, metavar="S", help="begin S seconds into the recording")
    rp.add_argument("--loop", action="store_true", help="play it again from --start until Ctrl-C")
    rp.set_defaults(func=cmd_replay)

    to = sub.add_parser("topic", help="a live world's keys, the ROS 2 way: list, echo KEY, hz KEY")
    verbs = to.add_subparsers(dest="verb", required=True, parser_class=type(to), metavar="{list,echo,hz}")
    tl = verbs.add_parser("list", help="every key published over a while, with its schema and rate; live services")
    te = verbs.add_parser("echo", help="each message on KEY as one line of JSON")
    th = verbs.add_parser("hz", help="rate, gaps and jitter, and bytes/s on KEY, every second")
    for verb in (tl, te, th):
        zenoh_opts(verb)
        verb.add_argument("--wait", type=float, default=60.0, help="seconds to wait for the env's router to answer")
        verb.set_defaults(func=cmd_topic)
    tl.add_argument("--listen", type=float, default=2.0, metavar="S", help="seconds to listen before listing")
    for verb in (te, th):
        verb.add_argument("key", help="a key under the world (env/events, robot/*/state) or a full sqkf/… key")
    te.add_argument("--count", type=int, help="stop after this many messages (default: until Ctrl-C)")
    th.add_argument("--window", type=int, default=1000, help="the figures are of the last N messages")

    info = sub.add_parser("info", help="what a recording holds: world, duration, rounds, messages per topic")
    info.add_argument("file", help="an .mcap recording")
    info.set_defaults(func=cmd_info)

    br = sub.add_parser("bridge", help="serve a live world to another tool")
    tools = br.add_subparsers(dest="tool", required=True, parser_class=type(br))
    fox = tools.add_parser("foxglove", help="a live world in Foxglove or Lichtblick, over Foxglove's WebSocket "
                           "protocol: each message as JSON with its schema, and the 3-D scene")
    zenoh_opts(fox)
    fox.add_argument("--wait", type=float, default=60.0, help="seconds to wait for the env's router to answer")
    fox.add_argument("--host", default="127.0.0.1", help="address to serve on (0.0.0.0: every interface)")
    fox.add_argument("--port", type=int, default=8765, help="WebSocket port (0: any free one, printed)")
    fox.add_argument("--duration", type=float, help="stop after this many seconds (default: until Ctrl-C)")
    fox.set_defaults(func=cmd_bridge_foxglove)

    rn = sub.add_parser("render", help="draw a recorded round as .png, .gif or .mp4")
    rn.add_argument("file", help="an .mcap recording")
    rn.add_argument("--out", required=True, help="round.png | round.gif | round.mp4")
    rn.add_argument("--round", type=int, help="which round (default: the first recorded)")
    rn.add_argument("--fps", type=float, default=20.0, help="frames per second of a .gif or .mp4")
    rn.add_argument("--max-frames", type=int, default=300, help="at most this many frames (steps are skipped evenly)")
    rn.set_defaults(func=cmd_render)
