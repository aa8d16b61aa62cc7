"""``sqkf experiment``: the thesis protocol (§4.3, §3.5.4) over learners, seeds and parameter
values, with tables of mean ± spread across seeds and the thesis's figures."""

from __future__ import annotations

import argparse
import functools
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence


from world.options import world_from_args, world_opts

__all__ = ["cmd_experiment", "add_experiment_command", "parse_sweep", "parse_seeds"]


if TYPE_CHECKING:
    from rich.console import Console


@functools.cache
def console() -> "Console":
    """The command's console, made when first printed to (rich stays out of other commands' start-up)."""
    from rich.console import Console

    return Console(width=140)

THESIS = {
    "independent": "5000→1000; 1200 (3.32, 4.11)",
    "team": "5000 cap (3.33)",
    "sqkf": "1500→300; r .05→1.15 (4.3/4.4)",
    "sqkf+planner": "1500→300 (4.3), SQKF with §2.5's planner",
    "sequential": "– (SQKF without its filter)",
    "sqkf+planner-annealed": "1500→300 (4.3), §4.2.1's τ over the run",
    "sqkf+planner-mapped": "1500→300 (4.3), and §2.5's open points by experiment",
}
COMPARE_LEARNERS = ("independent", "team", "sqkf", "sqkf+planner", "sequential", "sqkf-state", "iqkf", "hysteretic",
                    "lenient", "distributed", "vdn")
THESIS_LEARNERS = ("independent", "team", "sqkf", "sqkf+planner", "sequential")
THESIS_ROUNDS, COMPARE_ROUNDS = (500, 10_000, 500), (100, 1000, 100)
DEFAULT_SEEDS = {"thesis": (0, 1, 2), "sweep": (0, 1, 2)}  # the others: seed 0
LOCAL_JOBS = 2  # local processes at once by default: one per core of a two-core machine


def parse_seeds(text: str) -> list[int]:
    """``0,1,2`` or ``0-4``."""
    try:
        if "-" in text and "," not in text:
            lo, hi = (int(v) for v in text.split("-"))
            seeds = list(range(lo, hi + 1))
        else:
            seeds = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ValueError(f"--seeds {text!r}: expected seeds like 0,1,2 or 0-4") from None
    if not seeds or len(set(seeds)) != len(seeds):
        raise ValueError(f"--seeds {text!r}: give at least one seed, each once")
    return seeds


def parse_sweep(text: str) -> tuple[str, list[str]]:
    """``PARAM=V1,V2,…`` → (PARAM, [V1, V2, …]); PARAM must be a learner or world field."""
    from world.config import WorldConfig
    from learning.learners import LearnerConfig

    name, sep, values = text.partition("=")
    name = name.strip()
    vals = [v.strip() for v in values.split(",") if v.strip()]
    if not sep or not name or not vals:
        raise ValueError(f"sweep {text!r}: expected PARAM=V1,V2,… (e.g. learning_rate=0.8,0.3,0.1,0.05)")
    if name not in LearnerConfig.model_fields and name not in WorldConfig.model_fields:
        raise ValueError(f"sweep {name!r}: not a learner or world parameter; learner parameters are "
                         f"{', '.join(sorted(LearnerConfig.model_fields))}")
    if len(set(vals)) != len(vals):
        raise ValueError(f"sweep {text!r}: a value is given twice")
    return name, vals


def _cases(args: argparse.Namespace, world: Any, given: dict[str, Any]) -> list[tuple[str, Any, Any]]:
    from world.config import WorldConfig
    from learning.learners import LearnerConfig
    from learning.training.variants import learner_config, study_cases

    if args.which in ("thesis", "compare", "sweep"):
        default = {"thesis": THESIS_LEARNERS, "compare": COMPARE_LEARNERS, "sweep": ("sqkf",)}[args.which]
        labels = [s.strip() for s in (args.learners or ",".join(default)).split(",") if s.strip()]
        if args.which != "sweep":
            return [(lbl, world, learner_config(lbl, world.n_robots, given)) for lbl in labels]
        param, values = parse_sweep(args.param or "")
        cases = []
        for lbl in labels:
            for v in values:
                w = WorldConfig(**{**world.model_dump(), param: v}) if param in WorldConfig.model_fields else world
                over = {param: v} if param in LearnerConfig.model_fields else {}
                cases.append((f"{lbl} {param}={v}", w, learner_config(lbl, w.n_robots, given, **over)))
        return cases
    return study_cases(args.which, world)


def cmd_experiment(args: argparse.Namespace) -> int:
    from transport.files import atomic_write_bytes
    from learning.training.experiment import Protocol
    from learning.training.report import (aggregate, comparison_markdown, results_markdown, results_table,
                                             write_figures)
    from learning.training.runner import JobsFailed, run_jobs, seed_jobs
    from learning.training.variants import read_learner_config

    world = world_from_args(args)
    _writable(Path(args.out))
    backend = None
    if args.cluster is not None:
        from learning.training.cluster import RayCluster

        backend = RayCluster(args.cluster)  # no Ray, a bad address, no head: said here, before any work
    sizes = COMPARE_ROUNDS if args.which == "compare" else THESIS_ROUNDS
    seeds = parse_seeds(args.seeds) if args.seeds else list(DEFAULT_SEEDS.get(args.which, (0,)))
    protocol = Protocol(untrained=sizes[0] if args.untrained is None else args.untrained,
                        train=sizes[1] if args.train is None else args.train,
                        trained=sizes[2] if args.trained is None else args.trained, seed=seeds[0],
                        checkpoint_every=args.checkpoint_every)
    cases = _cases(args, world, read_learner_config(args.learner_config))
    out = Path(args.out) / args.which
    if args.which == "sweep":
        out = out / parse_sweep(args.param)[0]
    bounds = None
    if args.which == "compare" or args.optimal is not None:
        bounds = _bounds(cases, protocol, seeds, out, args.optimal, quiet=args.quiet)
    jobs = seed_jobs(cases, protocol, seeds, out, bounds)
    try:
        results = run_jobs(jobs, args.jobs, show_progress=not args.quiet, backend=backend)
    except JobsFailed as exc:
        print(f"sqkf experiment: {exc}", file=sys.stderr, flush=True)
        return 1
    index = out / "summary.json"
    merged: dict[str, Any] = json.loads(index.read_text()) if index.exists() else {}  # earlier runs into this folder
    for label, _, _ in cases:
        entry = merged.setdefault(label, {"seeds": {}})
        entry.setdefault("seeds", {}).update({str(k): results[f"{label}@{k}"] for k in seeds})
        aggregate(entry)
    atomic_write_bytes(index, json.dumps(merged, indent=2).encode())
    labels = [label for label, _, _ in cases]
    shown = {label: merged[label] for label in labels}
    thesis = THESIS if args.which == "thesis" else None
    if not args.no_figures and not write_figures(out, list(merged), args.which, shown):
        console().print("[yellow]matplotlib not installed (extra 'plots'): skipping figures[/]")
    atomic_write_bytes(out / "results.md", results_markdown(shown, thesis, protocol, seeds).encode())
    console().print(results_table(f"sqkf experiment {args.which} (seeds {','.join(map(str, seeds))})", shown, thesis))
    if args.which == "compare":
        atomic_write_bytes(out / "comparison.md", comparison_markdown(merged, protocol).encode())  # with earlier runs
    console().print(f"results in {out}")
    return 0


def _writable(folder: Path) -> None:
    """This process writes every result and checkpoint, on a cluster too: it must be able to."""
    import tempfile

    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".probe-"):
            pass
    except OSError as exc:
        raise ValueError(f"--out {folder}: cannot write there ({exc.strerror or exc}); this process writes "
                         "every result and checkpoint, on a cluster too") from None


def _bounds(cases: Sequence[tuple[str, Any, Any]], protocol: Any, seeds: Sequence[int], out: Path,
            limit: int | None, quiet: bool) -> dict[tuple[str, int], list[int | None]]:
    """The optimal-planner bound of the evaluation layouts (the first ``limit``, or all), per
    world configuration and seed, cached in ``out/optimal.json``."""
    from dataclasses import replace

    from rich.progress import Progress

    from learning.training.optimal import layout_bounds

    rounds = max(protocol.untrained, protocol.trained)
    rounds = min(rounds, limit) if limit else rounds
    found: dict[tuple[str, int], list[int | None]] = {}
    by_world: dict[tuple[str, int], list[int | None]] = {}
    with Progress(disable=quiet) as bar:
        for label, world, _ in cases:
            for k in seeds:
                key = (world.model_dump_json(), k)
                if key not in by_world:
                    task = bar.add_task(f"optimal bound, seed {k}, {rounds} layouts", total=rounds)
                    by_world[key] = layout_bounds(world, replace(protocol, seed=k).eval_seed, rounds,
                                                  cache=out / "optimal.json",
                                                  progress=lambda n, t=task: bar.advance(t, n))
                found[(label, k)] = by_world[key]
    return found


def add_experiment_command(sub: argparse._SubParsersAction) -> None:
    ex = sub.add_parser("experiment", help="thesis protocol, a comparison, a parameter sweep or a study")
    ex.add_argument("which", choices=["thesis", "compare", "sweep", "p_threshold", "detection_radius", "forces",
                                      "robots"],
                    help="thesis: §4.3's protocol; compare: every learner; sweep: one parameter; the rest: Fig 3.27–3.30")
    ex.add_argument("param", nargs="?", help="sweep: PARAM=V1,V2,… (a learner or world parameter)")
    ex.add_argument("--learners", default=None,
                    help="thesis: default independent,team,sqkf,sqkf+planner,sequential; compare: all eleven; sweep: sqkf")
    ex.add_argument("--learner-config", metavar="FILE.json",
                    help="learner parameters: {field: value} for every learner, {\"sqkf\": {…}} for one")
    ex.add_argument("--seeds", help="seeds of the layouts and the learners' draws, e.g. 0,1,2 or 0-4 (default: "
                                    "thesis and sweep 0,1,2; the others 0)")
    ex.add_argument("--untrained", type=int, default=None, help="default 500 (compare: 100)")
    ex.add_argument("--train", type=int, default=None, help="default 10000 (compare: 1000)")
    ex.add_argument("--trained", type=int, default=None, help="default 500 (compare: 100)")
    ex.add_argument("--optimal", type=int, nargs="?", const=0, default=None, metavar="N",
                    help="also compute the optimal-planner bound of the first N evaluation layouts of each seed "
                         "(all without N; always on for compare)")
    ex.add_argument("--checkpoint-every", type=int, default=1000, help="training rounds between checkpoints (a run resumes from the last)")
    ex.add_argument("--jobs", type=int, default=None,
                    help=f"learner × seed runs at once, in processes on this machine (default {LOCAL_JOBS}; not with "
                         "--cluster, where each CPU of the cluster runs one)")
    ex.add_argument("--cluster", nargs="?", const="auto", default=None, metavar="ADDRESS",
                    help="run each job as a task on a Ray cluster: HEAD:6379, ray://HEAD:10001 or auto (the one "
                         "RAY_ADDRESS names, else the one started on this machine); results still written here "
                         "(extra 'cluster')")
    ex.add_argument("--out", required=True, metavar="FOLDER",
                    help="folder for the results, required (a later run adds to it; nothing is written elsewhere)")
    ex.add_argument("--quiet", action="store_true", help="no progress bars")
    ex.add_argument("--no-figures", action="store_true",
                    help="tables, CSV and summaries only, no plots (scripted or repeated runs; a later run can draw them)")
    world_opts(ex, seed_flag=False)
    ex.set_defaults(func=_checked)


def _checked(args: argparse.Namespace) -> int:
    if args.cluster is not None and args.jobs is not None:
        raise ValueError(f"--jobs {args.jobs} and --cluster: a cluster runs one job on each of its CPUs; leave --jobs out")
    if args.jobs is not None and args.jobs < 1:
        raise ValueError(f"--jobs: at least 1, got {args.jobs}")
    args.jobs = LOCAL_JOBS if args.jobs is None else args.jobs
    if args.which == "sweep" and not args.param:
        raise ValueError("experiment sweep: give PARAM=V1,V2,… (e.g. learning_rate=0.8,0.3,0.1,0.05)")
    if args.which != "sweep" and args.param:
        raise ValueError(f"experiment {args.which}: takes no {args.param!r} (PARAM=… is for sweep)")
    return cmd_experiment(args)
