"""The ``sqkf`` command: one entry point, one sub-command per job.

Sub-commands import their service lazily so ``sqkf --help`` stays fast.
"""

from __future__ import annotations

from robot_agent.threads import single_thread_blas

single_thread_blas()  # before numpy loads

import argparse
import json
import logging
import sys
from pathlib import Path
from typing import Any, Sequence

from rich.console import Console
from rich.table import Table

__all__ = ["main"]

console = Console(width=120)

def world_from_args(args: argparse.Namespace) -> Any:
    """The world the options name (`env_service.command.world_from_args`, imported when needed)."""
    from env_service.command import world_from_args as read

    return read(args)


def _learner(args: argparse.Namespace, n_robots: int, **overrides: Any) -> Any:
    """The learner the command line names: its variant, then ``--learner-config``, then ``overrides``."""
    from robot_agent.training.variants import learner_config, read_learner_config

    return learner_config(args.learner, n_robots, read_learner_config(getattr(args, "learner_config", None)),
                          **overrides)


def _overrides(args: argparse.Namespace) -> dict[str, Any]:
    """The learner fields the command line sets explicitly (over the parameters of loaded tables)."""
    from robot_agent.training.variants import given_fields, read_learner_config

    over = given_fields(read_learner_config(getattr(args, "learner_config", None)), args.learner)
    if getattr(args, "arbitrate", False):
        over["arbitrate"] = True
    return over


def train_tables(world: Any, lc: Any, seed: int, rounds: int, out: Path, variant: str,
                 progress: Any = None) -> dict[str, Any]:
    """Train a team in-process (the compiled trainer) and export its tables to ``out`` (§6.4)."""
    from robot_agent.learners.persistence import save_team
    from robot_agent.training.experiment import run_training
    from robot_agent.training.stats import phase_summary
    from robot_agent.training.trainer import make_trainer

    trainer = make_trainer(world, lc, seed=seed)
    results = run_training(trainer, rounds, progress or (lambda _p, _n: None))
    save_team(out, lc, [trainer.team.robot_arrays(i) for i in range(lc.n_robots)],
              {"seed": seed, "rounds_trained": rounds, "world": world.model_dump(), "variant": variant})
    return phase_summary(results)


def cmd_train(args: argparse.Namespace) -> int:
    world = world_from_args(args)
    summary = train_tables(world, _learner(args, world.n_robots), args.seed, args.rounds, Path(args.out),
                           args.learner)
    console.print_json(json.dumps(summary))
    console.print(f"tables written to {args.out}")
    return 0


def cmd_evaluate(args: argparse.Namespace) -> int:
    from env_service.config import WorldConfig
    from robot_agent.learners import LearnerConfig
    from robot_agent.learners.persistence import load_team_arrays, read_metadata
    from robot_agent.training.experiment import run_trained
    from robot_agent.training.stats import phase_summary
    from robot_agent.training.report import results_table
    from robot_agent.training.trainer import Trainer

    meta = read_metadata(Path(args.tables))
    lc = LearnerConfig(**meta["config"])
    world = WorldConfig(**meta.get("world", {})) if not args.world_config else world_from_args(args)
    robots, _ = load_team_arrays(Path(args.tables), lc)
    trainer = Trainer(world, lc, seed=args.seed)
    from robot_agent.learners import make_team

    team = make_team(lc, args.seed)
    for learner, arrays in zip(team, robots):
        learner.load_arrays(arrays)
    trainer.team.pack(team)
    results = run_trained(trainer, args.rounds, args.seed)
    console.print(results_table(f"evaluate {args.tables}", {meta.get("variant", lc.kind): {
        "untrained": {}, "trained": phase_summary(results)}}))
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    from robot_agent.cli_experiment import cmd_experiment

    args.which, args.param = "thesis", None
    args.untrained, args.train, args.trained = 30, args.train, 50
    args.learners = "independent,team,sqkf,sequential"
    args.checkpoint_every = 1000
    args.optimal = None
    args.world_config = args.learner_config = None
    args.robots = None
    args.max_steps = None
    args.seeds = str(args.seed)
    return cmd_experiment(args, world_from_args)


def _link(args: argparse.Namespace, salt: int):
    """The process's link options; each process draws its own faults (seed + salt)."""
    from protocol.faults import FaultSpec, LinkOptions

    base = args.seed if args.fault_seed is None else args.fault_seed
    return LinkOptions(rpc_timeout=args.rpc_timeout, rpc_retries=args.rpc_retries,
                       faults=FaultSpec.parse(args.faults) if args.faults else None, fault_seed=base * 7919 + salt)


def _triple(text: str, what: str) -> tuple[float, float, float]:
    try:
        x, y, t = (float(v) for v in text.split(","))
    except ValueError:
        raise ValueError(f"{what} {text!r}: expected x,y,theta") from None
    return x, y, t


def _body_options(args: argparse.Namespace) -> dict[str, Any]:
    """What a hardware body backend is built from (the sim body needs nothing)."""
    if args.backend == "sim":
        return {}
    return {"port": args.port, "model": args.model, "mm_per_unit": args.mm_per_unit,
            "origin": _triple(args.origin, "--origin")}


def cmd_pioneer_emulator(args: argparse.Namespace) -> int:
    from protocol.signals import stop_on_signals
    from robot_agent.pioneer.emulator import ArcosEmulator

    stop = stop_on_signals()
    emu = ArcosEmulator(args.model, name=args.name, pose=_triple(args.pose, "--pose"))
    print(f"PTY {emu.port}", flush=True)
    stop.wait()
    emu.close()
    return 0


def cmd_first_version(args: argparse.Namespace) -> int:
    from protocol.keys import Keys
    from protocol.keys import DEFAULT_CONNECT
    from robot_agent.evolution.process import run_role

    switch = None
    if args.goal_switch:
        try:
            step, xy = args.goal_switch.split(":")
            x, y = (float(v) for v in xy.split(","))
            switch = (int(step), (x, y))
        except ValueError:
            raise ValueError(f"--goal-switch {args.goal_switch!r}: expected STEP:X,Y") from None
    return run_role(args.role, Keys(args.world), args.connect or [DEFAULT_CONNECT], robot_id=args.id,
                    n_robots=args.robots, seed=args.seed, max_steps=args.max_steps, goal_switch=switch,
                    search=args.search, hold=args.hold, generations=args.generations, observed=args.observed)


def cmd_robot(args: argparse.Namespace) -> int:
    from protocol.keys import Keys
    from protocol.keys import DEFAULT_CONNECT
    from robot_agent.process import run_robot

    world = world_from_args(args)
    lc = _learner(args, world.n_robots, **({"arbitrate": True} if args.arbitrate else {}))
    return run_robot(args.id, lc, args.seed, Keys(args.world),
                     args.connect or ([] if args.zenoh_config else [DEFAULT_CONNECT]), args.rounds,
                     tables=Path(args.tables) if args.tables else None,
                     save=Path(args.save.replace("{id}", str(args.id))) if args.save else None,
                     wait_timeout=args.wait_timeout, trace=not args.no_trace, keep_threshold=args.keep_actions,
                     world_config=world, overrides=_overrides(args), body=args.backend,
                     body_options=_body_options(args),
                     zenoh_config=args.zenoh_config, team_timeout=args.team_timeout, link=_link(args, args.id),
                     checkpoint_every=args.checkpoint_every)


def cmd_security(args: argparse.Namespace) -> int:
    """Write a Zenoh config for mutual TLS (and, for the env, the access rules); see deploy/tls/."""
    from protocol.security import client_tls_config, env_tls_config
    from robot_agent.learners.persistence import atomic_write_bytes

    certs = Path(args.certs)
    if args.role == "env":
        cfg = env_tls_config(certs, args.robots, listen=args.listen or ["tls/0.0.0.0:7447"], world=args.world,
                             observers=args.observer or ["monitor"], vision=args.vision or ["vision"])
        name = "env"
    else:
        if args.role == "robot" and args.id is None:
            raise ValueError("security config robot: --id is required (the certificate is robot-<id>)")
        name = f"robot-{args.id}" if args.role == "robot" else (args.name or args.role)
        cfg = client_tls_config(certs, name, connect=args.connect or ["tls/127.0.0.1:7447"])
    missing = [f for f in ("ca.pem", f"{name}.pem", f"{name}.key") if not (certs / f).is_file()]
    if missing:
        raise ValueError(f"--certs {certs}: missing {', '.join(missing)} (make them with deploy/tls/make-certs.sh)")
    atomic_write_bytes(Path(args.out), (json.dumps(cfg, indent=2) + "\n").encode())
    print(f"wrote {args.out} ({args.role} {name})")
    return 0


def cmd_router(args: argparse.Namespace) -> int:
    """A bare Zenoh router session (zenohd is not on PyPI): the hub of a larger site."""
    import signal
    import threading

    from protocol.zenoh_transport import ZenohTransport

    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    transport = ZenohTransport.open("router", listen=args.listen or ["tcp/0.0.0.0:7447"], connect=args.connect,
                                    admin=True, config_file=args.zenoh_config)
    try:
        print("READY " + " ".join(transport.router_locators()), flush=True)
        stop.wait()
    finally:
        transport.close()
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    """The main job: train the team in-process (as the thesis trained in simulation and loaded
    the tables into the robots, §6.4), then play rounds with the env and every robot as its
    own process, on layouts the training never saw."""
    import tempfile
    import time

    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from robot_agent.launch import LocalSystem
    from robot_agent.training.experiment import Protocol

    world = world_from_args(args)
    t0 = time.monotonic()
    tables = Path(args.tables) if args.tables else None
    scratch = tempfile.TemporaryDirectory(prefix="sqkf-run-")
    try:
        seed = args.seed
        if tables is None and args.train > 0:
            lc = _learner(args, world.n_robots, **({"arbitrate": True} if args.arbitrate else {}))
            tables = Path(scratch.name) / "tables.npz"
            with Progress(TextColumn("training {task.description}"), BarColumn(), MofNCompleteColumn(),
                          TimeElapsedColumn(), console=console) as bar:
                task = bar.add_task(f"{args.learner} in-process", total=args.train)
                summary = train_tables(world, lc, args.seed, args.train, tables, args.learner,
                                       lambda _p, n: bar.advance(task, n))
            console.print(f"trained {args.train} rounds in {time.monotonic() - t0:.1f} s: the last "
                          f"{args.train} rounds took {summary['steps_mean']:.0f} steps on average, "
                          f"{summary['success_rate']:.0%} reached the goal")
            seed = Protocol(seed=args.seed).eval_seed  # play layouts the training did not see
        robot_args = ["--learner-config", args.learner_config] if args.learner_config else []
        if args.arbitrate:
            robot_args.append("--arbitrate")
        t1 = time.monotonic()
        with LocalSystem(args.robots, learner=args.learner, rounds=args.rounds, seed=seed, world=args.world,
                         max_steps=args.max_steps, tables=tables, robot_args=robot_args,
                         world_config=Path(args.world_config) if args.world_config else None,
                         connect_session=False) as system:
            codes = system.wait_robots(args.timeout)
            rounds = system.events("RoundEvent")
            steps = len(system.events("StepEvent"))
    finally:
        scratch.cleanup()
    elapsed = time.monotonic() - t1
    trained = f"tables from {args.tables}" if args.tables else (f"trained {args.train} rounds" if args.train else
                                                               "untrained")
    table = Table(title=f"sqkf run: {args.robots} robots ({args.learner}, {trained}), layouts of seed {seed}, "
                        "each robot its own process")
    for col in ("round", "steps", "reached", "reward sum", "avg reward"):
        table.add_column(col, justify="right")
    for r in rounds:
        table.add_row(str(r["round"]), str(r["steps"]), "yes" if r["reached"] else "no", f"{r['reward_sum']:.2f}",
                      f"{r['reward_sum'] / max(1, r['steps']):.3f}")
    console.print(table)
    reached = sum(1 for r in rounds if r["reached"])
    console.print(f"{reached} of {len(rounds)} rounds reached the goal; {steps} steps in {elapsed:.1f} s including "
                  f"start-up ({steps / max(elapsed, 1e-9):.0f} steps/s); {time.monotonic() - t0:.1f} s in all")
    console.print(f"robot exit codes {codes}")
    return 0 if all(c == 0 for c in codes) and len(rounds) == args.rounds else 1


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sqkf", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)

    def world_opts(sp: argparse.ArgumentParser, seed: int | None = 0) -> None:
        sp.add_argument("--world-config", help="JSON file of WorldConfig fields")
        sp.add_argument("--robots", type=int, help="number of robots (default 3)")
        sp.add_argument("--max-steps", type=int, help="step cap per round (default 5000)")
        sp.add_argument("--seed", type=int, default=seed)

    def learner_opts(sp: argparse.ArgumentParser) -> None:
        sp.add_argument("--learner-config", metavar="FILE.json",
                        help="learner parameters: {field: value}, or {\"sqkf\": {…}} for one learner (README)")

    from env_service.command import add_env_command
    from robot_agent.cli_experiment import add_experiment_command

    add_experiment_command(sub, world_opts, world_from_args)

    tr = sub.add_parser("train", help="train a team in-process and export its tables")
    tr.add_argument("--learner", default="sqkf")
    tr.add_argument("--rounds", type=int, default=1000)
    tr.add_argument("--out", default="tables.npz")
    learner_opts(tr)
    world_opts(tr)
    tr.set_defaults(func=cmd_train)

    ev = sub.add_parser("evaluate", help="evaluate exported tables (reloaded at each round start)")
    ev.add_argument("--tables", required=True)
    ev.add_argument("--rounds", type=int, default=100)
    world_opts(ev)
    ev.set_defaults(func=cmd_evaluate)

    def zenoh_opts(sp: argparse.ArgumentParser) -> None:
        sp.add_argument("--world", default="default", help="namespace: experiments sharing a LAN use different ones")
        sp.add_argument("--connect", action="append", default=[], help="Zenoh endpoint to connect to (repeatable)")
        sp.add_argument("--zenoh-config", help="a Zenoh JSON5 config file (see deploy/); --listen/--connect override")

    def link_opts(sp: argparse.ArgumentParser) -> None:
        sp.add_argument("--rpc-timeout", type=float, default=2.0, help="seconds an RPC waits for its reply")
        sp.add_argument("--rpc-retries", type=int, default=2, help="times an RPC with no reply is sent again")
        sp.add_argument("--faults", metavar="SPEC",
                        help="inject faults into what this process sends, e.g. drop=0.05,delay=0.1,duplicate=0.01,"
                             "reorder=0.01,delay_ms=20 (§1.2: the channel as a disturbance)")
        sp.add_argument("--fault-seed", type=int, default=None, help="seed of the fault draws (default: --seed)")

    add_env_command(sub, zenoh_opts, link_opts, world_opts, lambda a: _link(a, 1000))

    se = sub.add_parser("security", help="Zenoh configs for mutual TLS and access control (deploy/tls/)")
    se.add_argument("action", choices=["config"])
    se.add_argument("role", choices=["env", "robot", "vision", "observer"])
    se.add_argument("--certs", required=True, help="the folder deploy/tls/make-certs.sh wrote")
    se.add_argument("--out", required=True, help="the JSON5 config file to write")
    se.add_argument("--id", type=int, help="robot: its id (its certificate is robot-<id>)")
    se.add_argument("--name", help="vision/observer: its certificate's name (default: vision / observer)")
    se.add_argument("--robots", type=int, default=3, help="env: robots 0..N-1 get access rules")
    se.add_argument("--world", default="*", help="env: the world the rules cover (* for any)")
    se.add_argument("--listen", action="append", default=[], help="env: tls/ endpoint (default tls/0.0.0.0:7447)")
    se.add_argument("--connect", action="append", default=[], help="clients: the env's tls/ endpoint")
    se.add_argument("--observer", action="append", default=[], help="env: an observer's certificate name")
    se.add_argument("--vision", action="append", default=[], help="env: a vision agent's certificate name")
    se.set_defaults(func=cmd_security)

    rt = sub.add_parser("router", help="a standalone Zenoh router (for the router set-up in deploy/)")
    rt.add_argument("--listen", action="append", default=[])
    rt.add_argument("--connect", action="append", default=[])
    rt.add_argument("--zenoh-config")
    rt.set_defaults(func=cmd_router)

    ro = sub.add_parser("robot", help="one robot agent process")
    zenoh_opts(ro)
    ro.add_argument("--id", type=int, required=True, help="position in the sequence, 0-based")
    link_opts(ro)
    ro.add_argument("--learner", default="sqkf")
    learner_opts(ro)
    ro.add_argument("--rounds", type=int, default=1)
    ro.add_argument("--tables", help="start from tables exported by `sqkf train`")
    ro.add_argument("--save", help="write this robot's tables here when done ('{id}' becomes the robot id)")
    ro.add_argument("--checkpoint-every", type=int, default=0, metavar="N",
                    help="with --save: also write the tables every N rounds (atomically), so a killed robot "
                         "restarted with --tables FILE keeps what it learned")
    ro.add_argument("--wait-timeout", type=float, default=2.0, help="seconds before a sleeping robot re-asks the env")
    ro.add_argument("--team-timeout", type=float, default=60.0,
                    help="seconds to wait for the team to assemble, and for a lost env to come back")
    ro.add_argument("--no-trace", action="store_true", help="do not publish the trace of the RPCs served")
    ro.add_argument("--keep-actions", type=float, metavar="THRESHOLD",
                    help="§6.4 policy: keep the previous push unless its reward fell below THRESHOLD")
    from robot_agent.bodies import BODIES

    ro.add_argument("--backend", default="sim", choices=sorted(BODIES), help="who carries out the pushes")
    ro.add_argument("--port", help="pioneer: the serial port (e.g. /dev/ttyUSB0, or an emulator's pty)")
    ro.add_argument("--model", default="p3dx", choices=["p3dx", "p3at"])
    ro.add_argument("--mm-per-unit", type=float, default=10.0, help="pioneer: millimetres per world unit")
    ro.add_argument("--origin", default="0,0,0", help="pioneer: world pose x,y,theta of the odometry origin")
    ro.add_argument("--arbitrate", action="store_true",
                    help="§2.5: hand decisions to the leader's planner (robot 0) when a local minimum is detected")
    world_opts(ro)
    ro.set_defaults(func=cmd_robot)

    ru = sub.add_parser("run", help="train in-process, then env + N robots as separate processes on loopback; "
                                    "K rounds; a summary")
    ru.add_argument("--learner", default="sqkf+planner",
                    help="default: SQKF with §2.5's arbitrator and the leader's planner (Fig 2.1's top level)")
    learner_opts(ru)
    ru.add_argument("--rounds", type=int, default=2)
    ru.add_argument("--train", type=int, default=1000,
                    help="rounds to train in-process first (0: untrained robots); not with --tables")
    ru.add_argument("--arbitrate", action="store_true", help="§2.5's learning/planning switch, in training and play")
    ru.add_argument("--world", default=None)
    ru.add_argument("--tables", help="play with these tables (from `sqkf train`) instead of training first")
    ru.add_argument("--timeout", type=float, default=600.0)
    world_opts(ru)
    ru.set_defaults(func=cmd_run, robots=3)

    de = sub.add_parser("demo", help="short seeded training + evaluation of every learner")
    de.add_argument("--train", type=int, default=300)
    de.add_argument("--seed", type=int, default=0)
    de.add_argument("--jobs", type=int, default=2)
    de.add_argument("--out", default="results/demo")
    de.add_argument("--quiet", action="store_true")
    de.set_defaults(func=cmd_demo)

    fv = sub.add_parser("first-version", help="the first-version system's agents (§3.3): world, learner, assistant")
    zenoh_opts(fv)
    fv.add_argument("role", choices=["world", "learner", "assistant"])
    fv.add_argument("--id", type=int, default=0, help="assistant: which robot")
    fv.add_argument("--robots", type=int, default=3)
    fv.add_argument("--seed", type=int, default=0)
    fv.add_argument("--max-steps", type=int, default=400)
    fv.add_argument("--goal-switch", help="world: STEP:X,Y moves the goal at that step (Fig 3.11: 40:385,60)")
    fv.add_argument("--search", action="store_true", help="world: the robots first wander to find the box (§3.3.3)")
    fv.add_argument("--hold", type=float, help="world: after this many seconds without a new command the robots "
                                               "keep executing the last one (§3.3.2.2)")
    fv.add_argument("--generations", type=int, default=15, help="learner: GA generations per decision")
    fv.add_argument("--observed", action="store_true",
                    help="world: the vision agent (sqkf vision --world-size 400,400) is the world-state source")
    fv.set_defaults(func=cmd_first_version)

    pe = sub.add_parser("pioneer-emulator", help="an ARCOS robot emulator on a pty (prints PTY <path>)")
    pe.add_argument("--model", default="p3dx", choices=["p3dx", "p3at"])
    pe.add_argument("--name", default="sqkf-emulator")
    pe.add_argument("--pose", default="0,0,0", help="start pose x,y (mm), theta (rad)")
    pe.set_defaults(func=cmd_pioneer_emulator)

    from observer.command import add_observer_commands
    from vision_service.command import add_vision_command

    add_observer_commands(sub, zenoh_opts)
    add_vision_command(sub, zenoh_opts)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    logging.basicConfig(level=logging.WARNING, format="%(name)s: %(levelname)s: %(message)s")
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except (ValueError, OSError) as exc:
        console.print(f"[red]error:[/] {exc}")
        return 2


if __name__ == "__main__":
    sys.exit(main())
