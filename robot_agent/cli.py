"""The ``sqkf`` command: one entry point, one sub-command per job.

Sub-commands import their service lazily so ``sqkf --help`` stays fast.
"""

from __future__ import annotations

from robot_agent.threads import single_thread_blas

single_thread_blas()  # before numpy loads

import argparse
import json
import sys
from pathlib import Path
from typing import Any, Sequence

from rich.console import Console
from rich.table import Table

__all__ = ["main"]

console = Console(width=120)

THESIS = {
    "independent": "5000→1000; 1200 (3.32, 4.11)",
    "team": "5000 cap (3.33)",
    "sqkf": "1500→300; r .05→1.15 (4.3/4.4)",
    "sequential": "ablation",
}


def _world(args: argparse.Namespace) -> Any:
    from env_service.config import WorldConfig

    data: dict[str, Any] = {}
    if getattr(args, "world_config", None):
        data = json.loads(Path(args.world_config).read_text())
    if getattr(args, "robots", None):
        data["n_robots"] = args.robots
    if getattr(args, "max_steps", None):
        data["max_steps"] = args.max_steps
    return WorldConfig(**data)


def results_table(title: str, summaries: dict[str, dict[str, Any]], thesis: dict[str, str] | None = None) -> Table:
    table = Table(title=title)
    bounded = any("steps_over_optimal_median" in s.get("trained", {}) for s in summaries.values())
    for col in ("case", "phase", "rounds", "steps", "median", "p90", "success", "reward") + (
            ("÷ optimal",) if bounded else ()):
        table.add_column(col, justify="right" if col not in ("case", "phase") else "left")
    if thesis:
        table.add_column("thesis", style="dim")
    for label, summary in summaries.items():
        for phase in ("untrained", "trained"):
            s = summary[phase]
            if not s.get("rounds"):
                continue
            row = [label, phase, str(s["rounds"]), f"{s['steps_mean']:.0f}", f"{s['steps_median']:.0f}",
                   f"{s['steps_p90']:.0f}", f"{s['success_rate']:.0%}", f"{s['avg_reward_mean']:.3f}"]
            if bounded:
                ratio = s.get("steps_over_optimal_median")
                row.append("–" if ratio is None else f"{ratio:.1f}")
            if thesis:
                row.append(thesis.get(label, "") if phase == "untrained" else "")
            table.add_row(*row)
    return table


def _write_figures(out: Path, labels: Sequence[str]) -> None:
    """Density plots and learning curves from the rounds.csv files of each case."""
    from robot_agent.training.plots import density_figure, learning_curve_figure, plots_available
    from robot_agent.training.runner import case_dir
    from robot_agent.training.trainer import RoundResult

    if not plots_available():
        console.print("[yellow]matplotlib not installed (extra 'plots'): skipping figures[/]")
        return
    import csv

    phases: dict[str, dict[str, list[RoundResult]]] = {}
    for label in labels:
        folder = case_dir(out, label)
        path = folder / "rounds.csv"
        if not path.exists():
            continue
        per: dict[str, list[RoundResult]] = {"untrained": [], "train": [], "trained": []}
        with path.open() as fh:
            for row in csv.DictReader(fh):
                per[row["phase"]].append(RoundResult(int(row["round"]), int(row["steps"]), row["reached"] == "1",
                                                     float(row["reward_sum"]), int(row["blocked"])))
        phases[label] = per
        for metric, tag in (("steps", "steps"), ("average_reward", "reward")):
            density_figure({"before training": per["untrained"], "after training": per["trained"]}, metric,
                           f"{label}: before vs after training", folder / f"density_{tag}.png")
        learning_curve_figure(per["train"], folder / "learning_curve.png")
    for metric, tag in (("steps", "steps"), ("average_reward", "reward")):
        density_figure({lbl: p["trained"] for lbl, p in phases.items()}, metric, "after training, all cases",
                       out / f"compare_{tag}.png")


def cmd_experiment(args: argparse.Namespace) -> int:
    from robot_agent.training.experiment import Protocol
    from robot_agent.training.runner import run_cases
    from robot_agent.training.variants import learner_config, study_cases

    world = _world(args)
    sizes = COMPARE_ROUNDS if args.which == "compare" else THESIS_ROUNDS  # what a phase defaults to
    protocol = Protocol(untrained=sizes[0] if args.untrained is None else args.untrained,
                        train=sizes[1] if args.train is None else args.train,
                        trained=sizes[2] if args.trained is None else args.trained, seed=args.seed,
                        checkpoint_every=args.checkpoint_every)
    thesis = None
    if args.which in ("thesis", "compare"):
        chosen = args.learners or (",".join(COMPARE_LEARNERS) if args.which == "compare"
                                   else "independent,team,sqkf,sequential")
        labels = [s.strip() for s in chosen.split(",") if s.strip()]
        cases = [(lbl, world, learner_config(lbl, world.n_robots)) for lbl in labels]
        thesis = THESIS if args.which == "thesis" else None
    else:
        cases = study_cases(args.which, world)
    out = Path(args.out) / args.which
    bounds = None
    if args.which == "compare" or args.optimal:
        bounds = _bounds(cases, protocol, out, quiet=args.quiet)
    summaries = run_cases(cases, protocol, out, jobs=args.jobs, show_progress=not args.quiet, bounds=bounds)
    from robot_agent.learners.persistence import atomic_write_bytes

    index = out / "summary.json"
    merged = json.loads(index.read_text()) if index.exists() else {}  # cases run earlier into the same folder
    merged.update(summaries)
    atomic_write_bytes(index, json.dumps(merged, indent=2).encode())
    _write_figures(out, list(merged))
    console.print(results_table(f"sqkf experiment {args.which} (seed {args.seed})", summaries, thesis))
    if args.which == "compare":
        atomic_write_bytes(out / "comparison.md", comparison_markdown(merged, protocol).encode())  # with earlier runs
    console.print(f"results in {out}")
    return 0


COMPARE_LEARNERS = ("independent", "team", "sqkf", "sequential", "iqkf", "hysteretic", "lenient", "distributed", "vdn")
THESIS_ROUNDS, COMPARE_ROUNDS = (500, 10_000, 500), (100, 1000, 100)


def _bounds(cases: Sequence[tuple[str, Any, Any]], protocol: Any, out: Path, quiet: bool
            ) -> dict[str, list[int | None]]:
    """The optimal-planner bound of every evaluation layout, per world configuration (cached)."""
    from rich.progress import Progress

    from robot_agent.training.optimal import layout_bounds

    rounds = max(protocol.untrained, protocol.trained)
    found: dict[str, list[int | None]] = {}
    by_world: dict[str, list[int | None]] = {}
    with Progress(disable=quiet) as bar:
        for label, world, _ in cases:
            key = world.model_dump_json()
            if key not in by_world:
                task = bar.add_task(f"optimal bound, {rounds} layouts", total=rounds)
                by_world[key] = layout_bounds(world, protocol.eval_seed, rounds, cache=out / "optimal.json",
                                              progress=lambda n, t=task: bar.advance(t, n))
            found[label] = by_world[key]
    return found


def comparison_markdown(summaries: dict[str, dict[str, Any]], protocol: Any) -> str:
    """The README's comparison table: every learner on the same seeded layouts."""
    lines = ["| learner | steps before (median) | steps after (median) | reached after | avg reward after | "
             "steps ÷ optimal after (median) |",
             "|---|---:|---:|---:|---:|---:|"]
    for label, s in summaries.items():
        u, t = s["untrained"], s["trained"]
        ratio = t.get("steps_over_optimal_median")
        lines.append(f"| {label} | {u.get('steps_median', 0):.0f} | {t.get('steps_median', 0):.0f} | "
                     f"{t.get('success_rate', 0):.0%} | {t.get('avg_reward_mean', 0):.3f} | "
                     f"{'–' if ratio is None else f'{ratio:.1f}'} |")
    optimal = next((s["trained"].get("optimal_median") for s in summaries.values()
                    if s["trained"].get("optimal_median")), None)
    lines.append("")
    lines.append(f"{protocol.untrained} untrained, {protocol.train} training and {protocol.trained} trained rounds, "
                 f"seed {protocol.seed}; median optimal round: {optimal:.0f} steps." if optimal else "")
    return "\n".join(lines) + "\n"


def cmd_train(args: argparse.Namespace) -> int:
    from robot_agent.learners.persistence import save_team
    from robot_agent.training.experiment import run_training
    from robot_agent.training.stats import phase_summary
    from robot_agent.training.trainer import Trainer
    from robot_agent.training.variants import learner_config

    world = _world(args)
    lc = learner_config(args.learner, world.n_robots)
    trainer = Trainer(world, lc, seed=args.seed)
    results = run_training(trainer, args.rounds)
    save_team(Path(args.out), lc, [trainer.team.robot_arrays(i) for i in range(lc.n_robots)],
              {"seed": args.seed, "rounds_trained": args.rounds, "world": world.model_dump(), "variant": args.learner})
    console.print_json(json.dumps(phase_summary(results)))
    console.print(f"tables written to {args.out}")
    return 0


def cmd_evaluate(args: argparse.Namespace) -> int:
    from env_service.config import WorldConfig
    from robot_agent.learners import LearnerConfig
    from robot_agent.learners.persistence import load_team_arrays, read_metadata
    from robot_agent.training.experiment import run_trained
    from robot_agent.training.stats import phase_summary
    from robot_agent.training.trainer import Trainer

    meta = read_metadata(Path(args.tables))
    lc = LearnerConfig(**meta["config"])
    world = WorldConfig(**meta.get("world", {})) if not args.world_config else _world(args)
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
    args.which = "thesis"
    args.untrained, args.train, args.trained = 30, args.train, 50
    args.learners = "independent,team,sqkf,sequential"
    args.checkpoint_every = 1000
    args.optimal = False
    args.world_config = None
    args.robots = None
    args.max_steps = None
    return cmd_experiment(args)


def cmd_env(args: argparse.Namespace) -> int:
    from env_service.process import run_env
    from protocol.keys import Keys

    from robot_agent.cli_observe import DEFAULT_CONNECT

    listen = args.listen
    if not listen and not args.zenoh_config and args.mode == "router":
        listen = [DEFAULT_CONNECT]  # this host only, unless told otherwise (--listen tcp/0.0.0.0:7447 for a LAN)
    return run_env(_world(args), args.seed, Keys(args.world), listen, args.connect, mode=args.mode,
                   trace=not args.no_trace, event_log=Path(args.events) if args.events else None,
                   zenoh_config=args.zenoh_config, observed=args.observed, link=_link(args, 1000))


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


def _pioneer(args: argparse.Namespace) -> dict | None:
    if args.backend == "sim":
        return None
    if not args.port:
        raise ValueError("--backend pioneer needs --port (a serial device, or the pty sqkf pioneer-emulator prints)")
    return {"port": args.port, "model": args.model, "mm_per_unit": args.mm_per_unit,
            "origin": _triple(args.origin, "--origin")}


def cmd_pioneer_emulator(args: argparse.Namespace) -> int:
    from protocol.observe.live import stop_on_signals
    from robot_agent.pioneer.emulator import ArcosEmulator

    stop = stop_on_signals()
    emu = ArcosEmulator(args.model, name=args.name, pose=_triple(args.pose, "--pose"))
    print(f"PTY {emu.port}", flush=True)
    stop.wait()
    emu.close()
    return 0


def cmd_first_version(args: argparse.Namespace) -> int:
    from protocol.keys import Keys
    from robot_agent.cli_observe import DEFAULT_CONNECT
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
    from robot_agent.cli_observe import DEFAULT_CONNECT
    from robot_agent.process import run_robot
    from robot_agent.training.variants import learner_config

    world = _world(args)
    return run_robot(args.id, learner_config(args.learner, world.n_robots), args.seed, Keys(args.world),
                     args.connect or ([] if args.zenoh_config else [DEFAULT_CONNECT]), args.rounds,
                     tables=Path(args.tables) if args.tables else None,
                     save=Path(args.save.replace("{id}", str(args.id))) if args.save else None,
                     wait_timeout=args.wait_timeout, trace=not args.no_trace, keep_threshold=args.keep_actions,
                     arbitrate=world if args.arbitrate else None, pioneer=_pioneer(args),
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
    import time

    from env_service.launch import LocalSystem

    t0 = time.monotonic()
    with LocalSystem(args.robots, learner=args.learner, rounds=args.rounds, seed=args.seed, world=args.world,
                     max_steps=args.max_steps, tables=Path(args.tables) if args.tables else None,
                     world_config=Path(args.world_config) if args.world_config else None,
                     connect_session=False) as system:
        codes = system.wait_robots(args.timeout)
        rounds = system.events("RoundEvent")
        steps = len(system.events("StepEvent"))
    elapsed = time.monotonic() - t0
    table = Table(title=f"sqkf run: {args.robots} robots ({args.learner}), seed {args.seed}, each its own process")
    for col in ("round", "steps", "reached", "reward sum", "avg reward"):
        table.add_column(col, justify="right")
    for r in rounds:
        table.add_row(str(r["round"]), str(r["steps"]), "yes" if r["reached"] else "no", f"{r['reward_sum']:.2f}",
                      f"{r['reward_sum'] / max(1, r['steps']):.3f}")
    console.print(table)
    console.print(f"{steps} steps in {elapsed:.1f} s including start-up ({steps / elapsed:.0f} steps/s); "
                  f"robot exit codes {codes}")
    return 0 if all(c == 0 for c in codes) and len(rounds) == args.rounds else 1


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sqkf", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)

    def world_opts(sp: argparse.ArgumentParser) -> None:
        sp.add_argument("--world-config", help="JSON file of WorldConfig fields")
        sp.add_argument("--robots", type=int, help="number of robots (default 3)")
        sp.add_argument("--max-steps", type=int, help="step cap per round (default 5000)")
        sp.add_argument("--seed", type=int, default=0)

    ex = sub.add_parser("experiment", help="thesis protocol or a parameter study")
    ex.add_argument("which", choices=["thesis", "compare", "p_threshold", "detection_radius", "forces", "robots"])
    ex.add_argument("--learners", default=None,
                    help="thesis: default independent,team,sqkf,sequential; compare: all nine")
    ex.add_argument("--untrained", type=int, default=None, help="default 500 (compare: 100)")
    ex.add_argument("--train", type=int, default=None, help="default 10000 (compare: 1000)")
    ex.add_argument("--trained", type=int, default=None, help="default 500 (compare: 100)")
    ex.add_argument("--optimal", action="store_true",
                    help="also compute each evaluation layout's optimal-planner bound (always on for compare)")
    ex.add_argument("--checkpoint-every", type=int, default=1000)
    ex.add_argument("--jobs", type=int, default=2)
    ex.add_argument("--out", default="results")
    ex.add_argument("--quiet", action="store_true")
    world_opts(ex)
    ex.set_defaults(func=cmd_experiment)

    tr = sub.add_parser("train", help="train a team in-process and export its tables")
    tr.add_argument("--learner", default="sqkf")
    tr.add_argument("--rounds", type=int, default=1000)
    tr.add_argument("--out", default="tables.npz")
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

    en = sub.add_parser("env", help="the env / synchronisation service (Zenoh router: the rendezvous)")
    zenoh_opts(en)
    en.add_argument("--listen", action="append", default=[],
                    help="endpoint to listen on (default tcp/127.0.0.1:7447; tcp/0.0.0.0:7447 for a LAN)")
    en.add_argument("--mode", default="router", choices=["router", "peer", "client"],
                    help="router: the env is the rendezvous (default); client/peer: join a standalone `sqkf router`")
    en.add_argument("--events", help="also append every step/round event to this JSONL file")
    en.add_argument("--no-trace", action="store_true", help="do not publish the trace of the RPCs served")
    en.add_argument("--observed", action="store_true",
                    help="take the box pose from the vision agent (vision/poses) instead of the env's own state")
    link_opts(en)
    world_opts(en)
    en.set_defaults(func=cmd_env)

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
    ro.add_argument("--backend", default="sim", choices=["sim", "pioneer"], help="who carries out the pushes")
    ro.add_argument("--port", help="pioneer: the serial port (e.g. /dev/ttyUSB0, or an emulator's pty)")
    ro.add_argument("--model", default="p3dx", choices=["p3dx", "p3at"])
    ro.add_argument("--mm-per-unit", type=float, default=10.0, help="pioneer: millimetres per world unit")
    ro.add_argument("--origin", default="0,0,0", help="pioneer: world pose x,y,theta of the odometry origin")
    ro.add_argument("--arbitrate", action="store_true",
                    help="§2.5: hand decisions to the leader's planner (robot 0) when a local minimum is detected")
    world_opts(ro)
    ro.set_defaults(func=cmd_robot)

    ru = sub.add_parser("run", help="env + N robots as separate processes on loopback; K rounds; a summary")
    ru.add_argument("--learner", default="sqkf")
    ru.add_argument("--rounds", type=int, default=2)
    ru.add_argument("--world", default=None)
    ru.add_argument("--tables")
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

    from robot_agent.cli_observe import add_observer_commands

    add_observer_commands(sub, zenoh_opts)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except (ValueError, OSError) as exc:
        console.print(f"[red]error:[/] {exc}")
        return 2


if __name__ == "__main__":
    sys.exit(main())
