"""``sqkf run``, the main job: train the team in-process (as the thesis trained in simulation
and loaded the tables into the robots, §6.4), then play rounds with the env and every robot
as its own process, on layouts the training never saw."""

from __future__ import annotations

import argparse
import functools
import tempfile
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from learning.options import DEFAULT_LEARNER, LEARNERS, learner_from_args, learner_opts
from world.options import world_from_args, world_opts

__all__ = ["add_run_command"]

TRAIN_ROUNDS = 1000  # what `sqkf run` trains first unless told otherwise


if TYPE_CHECKING:
    from rich.console import Console
    from rich.table import Table


@functools.cache
def console() -> "Console":
    """The command's console, made when first printed to (rich stays out of other commands' start-up)."""
    from rich.console import Console

    return Console(width=120)


def _train_first(args: argparse.Namespace, world: Any, tables: Path) -> None:
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from learning.commands.training import train_tables

    t0 = time.monotonic()
    with Progress(TextColumn("training {task.description}"), BarColumn(), MofNCompleteColumn(),
                  TimeElapsedColumn(), console=console()) as bar:
        task = bar.add_task(f"{args.learner} in-process", total=args.train)
        summary = train_tables(world, learner_from_args(args, world.n_robots), args.seed, args.train, tables,
                               args.learner, lambda _p, n: bar.advance(task, n))
    console().print(f"trained {args.train} rounds in {time.monotonic() - t0:.1f} s: the last "
                  f"{args.train} rounds took {summary['steps_mean']:.0f} steps on average, "
                  f"{summary['success_rate']:.0%} reached the goal")


def _summary(args: argparse.Namespace, seed: int, rounds: list[dict[str, Any]]) -> Table:
    from rich.table import Table

    trained = f"tables from {args.tables}" if args.tables else (f"trained {args.train} rounds" if args.train else
                                                               "untrained")
    table = Table(title=f"sqkf run: {args.n_robots} robots ({args.learner}, {trained}), layouts of seed {seed}, "
                        "each robot its own process")
    for col in ("round", "steps", "reached", "reward sum", "avg reward"):
        table.add_column(col, justify="right")
    for r in rounds:
        table.add_row(str(r["round"]), str(r["steps"]), "yes" if r["reached"] else "no", f"{r['reward_sum']:.2f}",
                      f"{r['reward_sum'] / max(1, r['steps']):.3f}")
    return table


class LiveLine:
    """The one line `sqkf run` keeps up to date while the processes play: round, step,
    steps/s and the round's reward so far, folded from the env's event log."""

    def __init__(self, rounds: int) -> None:
        self.rounds = rounds
        self.round, self.step, self.reward, self.done = 0, 0, 0.0, 0
        self.t0, self.steps = time.monotonic(), 0

    def add(self, rows: list[dict[str, Any]]) -> None:
        for row in rows:
            data = row["data"]
            if row["schema"] == "StepEvent":
                if data["round"] != self.round or data["step"] == 0:
                    self.round, self.reward = data["round"], 0.0
                self.step, self.reward, self.steps = data["step"] + 1, self.reward + data["reward"], self.steps + 1
            elif row["schema"] == "RoundEvent":
                self.done += 1

    def text(self) -> str:
        rate = self.steps / max(time.monotonic() - self.t0, 1e-9)
        return (f"playing: round {min(self.round + 1, self.rounds)}/{self.rounds}, step {self.step}, "
                f"{rate:.0f} steps/s, reward so far {self.reward:+.2f} ({self.done} rounds done)")


def _check_inputs(args: argparse.Namespace, n_robots: int) -> None:
    """Every file the run will use, read as its processes will read it, before any starts."""
    from robot_agent.process import robot_learner

    config = learner_from_args(args, n_robots)  # a learner that cannot play this team is refused here
    if args.tables and args.train is not None:
        raise ValueError("--tables and --train: play loaded tables, or train first, not both")
    if args.save and (args.tables or args.train == 0):
        raise ValueError("--save keeps the tables trained first; with --tables or --train 0 nothing is trained")
    if args.tables:
        for robot in range(n_robots):
            robot_learner(config, robot, args.seed, Path(args.tables))
    for option, path in (("--save", args.save), ("--record", args.record)):
        if path and not Path(path).resolve().parent.is_dir():
            raise ValueError(f"{option} {path}: no folder {Path(path).resolve().parent} to write it in")


def _failures(system: Any, codes: list[int]) -> list[str]:
    """What each robot that failed said last (its log), one line each, a line said by all only once."""
    said: dict[str, list[int]] = {}
    for robot, code in enumerate(codes):
        if code != 0:
            lines = [ln for ln in system.robot_output(robot).read_text().splitlines() if ln.strip()]
            said.setdefault(lines[-1] if lines else f"exit code {code}, nothing said", []).append(robot)
    return [f"robot{'s' if len(ids) > 1 else ''} {', '.join(map(str, ids))}: {line}" for line, ids in said.items()]


def cmd_run(args: argparse.Namespace) -> int:
    from rich.live import Live

    from sqkf.harness import LocalSystem
    from learning.training.experiment import Protocol

    world = world_from_args(args)
    args.n_robots = world.n_robots
    _check_inputs(args, world.n_robots)
    if args.train is None:
        args.train = 0 if args.tables else TRAIN_ROUNDS
    t0 = time.monotonic()
    tables = Path(args.tables) if args.tables else None
    seed = args.seed
    with tempfile.TemporaryDirectory(prefix="sqkf-run-") as scratch:
        if tables is None and args.train > 0:
            tables = Path(args.save) if args.save else Path(scratch) / "tables.npz"
            _train_first(args, world, tables)
            seed = Protocol(seed=args.seed).eval_seed  # play layouts the training did not see
            if args.save:
                console().print(f"tables written to {args.save}")
        robot_args = ["--learner-config", args.learner_config] if args.learner_config else []
        if args.arbitrate:
            robot_args.append("--arbitrate")
        t1 = time.monotonic()
        with LocalSystem(world.n_robots, learner=args.learner, rounds=args.rounds, seed=seed, world=args.world,
                         max_steps=args.max_steps, tables=tables, robot_args=robot_args,
                         world_config=Path(args.world_config) if args.world_config else None,
                         connect_session=False, logs=True, own_session=True,
                         observers=[["record", str(args.record)]] if args.record else []) as system:
            line = LiveLine(args.rounds)
            with Live(line.text(), console=console(), auto_refresh=False) as live:
                def progress() -> None:
                    line.add(system.new_events())
                    live.update(line.text(), refresh=True)

                codes = system.wait_robots(args.timeout, progress)
                progress()  # the line as the run ended
            if not console().is_terminal:
                console().print()  # a terminal's Live ends its line itself
            rounds = system.events("RoundEvent")
            steps = len(system.events("StepEvent"))
            failures = _failures(system, codes)
            if args.record:
                system.stop_observers()
    elapsed = time.monotonic() - t1
    console().print(_summary(args, seed, rounds))
    reached = sum(1 for r in rounds if r["reached"])
    console().print(f"{reached} of {len(rounds)} rounds reached the goal; {steps} steps in {elapsed:.1f} s including "
                  f"start-up ({steps / max(elapsed, 1e-9):.0f} steps/s); {time.monotonic() - t0:.1f} s in all")
    console().print(f"robot exit codes {codes}")
    for line in failures:
        console().print(line, markup=False, highlight=False)
    if args.record:
        console().print(f"recorded to {args.record} (`sqkf info {args.record}`, `sqkf render {args.record} ...`)")
    return 0 if all(c == 0 for c in codes) and len(rounds) == args.rounds else 1


def add_run_command(sub: argparse._SubParsersAction) -> None:
    ru = sub.add_parser("run", help="train in-process, then env + N robots as separate processes on loopback; "
                                    "K rounds; a summary")
    ru.add_argument("--learner", default=DEFAULT_LEARNER, choices=LEARNERS,
                    help="the team's learner (sqkf+planner: SQKF with §2.5's arbitrator and the leader's planner, "
                         "Fig 2.1's top level)")
    learner_opts(ru)
    ru.add_argument("--rounds", type=int, default=2, help="rounds the processes play")
    ru.add_argument("--train", type=int, default=None,
                    help=f"rounds to train in-process first (default: {TRAIN_ROUNDS}; 0: untrained robots); "
                         "not with --tables")
    ru.add_argument("--arbitrate", action="store_true", help="§2.5's learning/planning switch, in training and play")
    ru.add_argument("--world", default=None, help="namespace of the run (default: a fresh one, so runs never meet)")
    ru.add_argument("--tables", help="play with these tables (from `sqkf train`) instead of training first")
    ru.add_argument("--timeout", type=float, default=600.0, help="seconds the processes may take")
    ru.add_argument("--save", metavar="FILE.npz", help="keep the tables trained first (for `sqkf robot --tables`)")
    ru.add_argument("--record", metavar="FILE.mcap", help="record the processes' traffic (`sqkf info`, `sqkf render`)")
    world_opts(ru)
    ru.set_defaults(func=cmd_run)
