"""``sqkf train``, ``sqkf evaluate`` and ``sqkf demo``: in-process training and evaluation
(§6.4: the thesis trained in simulation and loaded the tables into the robots)."""

from __future__ import annotations

import argparse
import functools
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable


from learning.options import DEFAULT_LEARNER, LEARNERS, learner_from_args, learner_opts
from world.options import world_from_args, world_opts

__all__ = ["add_training_commands", "train_tables"]


if TYPE_CHECKING:
    from rich.console import Console


@functools.cache
def console() -> "Console":
    """The command's console, made when first printed to (rich stays out of other commands' start-up)."""
    from rich.console import Console

    return Console(width=120)


def train_tables(world: Any, lc: Any, seed: int, rounds: int, out: Path, variant: str,
                 progress: Callable[[int, int], None] | None = None) -> dict[str, Any]:
    """Train a team in-process (the compiled trainer) and export its tables to ``out`` (§6.4)."""
    from learning.learners.persistence import save_team
    from learning.training.experiment import run_training
    from learning.training.stats import phase_summary
    from learning.training.trainer import make_trainer

    trainer = make_trainer(world, lc, seed=seed)
    results = run_training(trainer, rounds, progress or (lambda _p, _n: None))
    save_team(out, lc, [trainer.team.robot_arrays(i) for i in range(lc.n_robots)],
              {"seed": seed, "rounds_trained": rounds, "world": world.model_dump(), "variant": variant})
    return phase_summary(results)


def cmd_train(args: argparse.Namespace) -> int:
    world = world_from_args(args)
    summary = train_tables(world, learner_from_args(args, world.n_robots), args.seed, args.rounds, Path(args.out),
                           args.learner)
    console().print_json(json.dumps(summary))
    console().print(f"tables written to {args.out}")
    return 0


def cmd_evaluate(args: argparse.Namespace) -> int:
    from world.config import WorldConfig
    from learning.learners import LearnerConfig, make_team
    from learning.learners.persistence import load_team_arrays, read_metadata
    from learning.training.experiment import run_trained
    from learning.training.report import results_table
    from learning.training.stats import phase_summary
    from learning.training.trainer import Trainer

    meta = read_metadata(Path(args.tables))
    lc = LearnerConfig(**meta["config"])
    world = WorldConfig(**meta.get("world", {})) if not args.world_config else world_from_args(args)
    if args.robots and args.robots != lc.n_robots:  # a team's tables fit only its own size
        raise ValueError(f"--robots {args.robots}: {args.tables} holds the tables of a {lc.n_robots}-robot team")
    if args.max_steps:  # the cap is the user's to choose: it wins over the tables' world
        world = WorldConfig(**{**world.model_dump(), "max_steps": args.max_steps})
    robots, _ = load_team_arrays(Path(args.tables), lc)
    trainer = Trainer(world, lc, seed=args.seed)
    team = make_team(lc, args.seed)
    for learner, arrays in zip(team, robots):
        learner.load_arrays(arrays)
    trainer.team.pack(team)
    results = run_trained(trainer, args.rounds, args.seed)
    console().print(results_table(f"evaluate {args.tables}", {meta.get("variant", lc.kind): {
        "untrained": {}, "trained": phase_summary(results)}}))
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    """A short ``experiment thesis`` of four learners on one seed."""
    from learning.commands.experiment import cmd_experiment

    args.which, args.param = "thesis", None
    args.untrained, args.trained = 30, 50
    args.learners = "independent,team,sqkf,sequential"
    args.checkpoint_every = 1000
    args.optimal = None
    args.world_config = args.learner_config = None
    args.robots = None
    args.max_steps = None
    args.seeds = str(args.seed)
    return cmd_experiment(args)


def add_training_commands(sub: argparse._SubParsersAction) -> None:
    tr = sub.add_parser("train", help="train a team in-process and export its tables")
    tr.add_argument("--learner", default=DEFAULT_LEARNER, choices=LEARNERS, help="the learner to train")
    tr.add_argument("--rounds", type=int, default=1000, help="training rounds")
    tr.add_argument("--out", required=True, metavar="FILE.npz",
                    help="where to write the tables (with a .json of metadata), required")
    learner_opts(tr)
    world_opts(tr)
    tr.set_defaults(func=cmd_train)

    ev = sub.add_parser("evaluate", help="evaluate exported tables (reloaded at each round start)")
    ev.add_argument("--tables", required=True, help="tables written by `sqkf train` (their metadata give the learner and team)")
    ev.add_argument("--rounds", type=int, default=100, help="rounds to evaluate")
    world_opts(ev)
    ev.set_defaults(func=cmd_evaluate)

    de = sub.add_parser("demo", help="short seeded training + evaluation of every learner")
    de.add_argument("--train", type=int, default=300, help="training rounds of each learner")
    de.add_argument("--seed", type=int, default=0, help="seed of the layouts and the learners' draws")
    de.add_argument("--jobs", type=int, default=2, help="learners trained at once (processes)")
    de.add_argument("--out", required=True, metavar="FOLDER", help="folder for the results, required")
    de.add_argument("--quiet", action="store_true", help="no progress bars")
    de.set_defaults(func=cmd_demo)
