"""``sqkf experiment``: the thesis protocol (§4.3, §3.5.4) over learners, seeds and parameter
values, with tables of mean ± spread across seeds and the thesis's figures."""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path
from typing import Any, Callable, Sequence

from rich.console import Console
from rich.table import Table

__all__ = ["cmd_experiment", "add_experiment_command", "results_table", "results_markdown", "comparison_markdown",
           "parse_sweep", "parse_seeds"]

console = Console(width=140)

THESIS = {
    "independent": "5000→1000; 1200 (3.32, 4.11)",
    "team": "5000 cap (3.33)",
    "sqkf": "1500→300; r .05→1.15 (4.3/4.4)",
    "sqkf+planner": "1500→300 (4.3), SQKF with §2.5's planner",
    "sequential": "– (SQKF without its filter)",
}
COMPARE_LEARNERS = ("independent", "team", "sqkf", "sqkf+planner", "sequential", "sqkf-state", "iqkf", "hysteretic",
                    "lenient", "distributed", "vdn")
THESIS_LEARNERS = ("independent", "team", "sqkf", "sqkf+planner", "sequential")
THESIS_ROUNDS, COMPARE_ROUNDS = (500, 10_000, 500), (100, 1000, 100)
DEFAULT_SEEDS = {"thesis": (0, 1, 2), "sweep": (0, 1, 2)}  # the others: seed 0
PHASES = ("untrained", "trained")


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
    from env_service.config import WorldConfig
    from robot_agent.learners import LearnerConfig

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
    from env_service.config import WorldConfig
    from robot_agent.learners import LearnerConfig
    from robot_agent.training.variants import learner_config, study_cases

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


def cmd_experiment(args: argparse.Namespace, world_of: Callable[[argparse.Namespace], Any]) -> int:
    from robot_agent.learners.persistence import atomic_write_bytes
    from robot_agent.training.experiment import Protocol
    from robot_agent.training.runner import run_jobs, seed_jobs
    from robot_agent.training.variants import read_learner_config

    world = world_of(args)
    sizes = COMPARE_ROUNDS if args.which == "compare" else THESIS_ROUNDS
    seeds = parse_seeds(args.seeds) if args.seeds else ([args.seed] if args.seed is not None
                                                        else list(DEFAULT_SEEDS.get(args.which, (0,))))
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
    results = run_jobs(jobs, args.jobs, show_progress=not args.quiet)
    index = out / "summary.json"
    merged: dict[str, Any] = json.loads(index.read_text()) if index.exists() else {}  # earlier runs into this folder
    for label, _, _ in cases:
        entry = merged.setdefault(label, {"seeds": {}})
        entry.setdefault("seeds", {}).update({str(k): results[f"{label}@{k}"] for k in seeds})
        _aggregate(entry)
    atomic_write_bytes(index, json.dumps(merged, indent=2).encode())
    labels = [label for label, _, _ in cases]
    shown = {label: merged[label] for label in labels}
    thesis = THESIS if args.which == "thesis" else None
    _write_figures(out, list(merged), args.which, shown)
    atomic_write_bytes(out / "results.md", results_markdown(shown, thesis, protocol, seeds).encode())
    console.print(results_table(f"sqkf experiment {args.which} (seeds {','.join(map(str, seeds))})", shown, thesis))
    if args.which == "compare":
        atomic_write_bytes(out / "comparison.md", comparison_markdown(merged, protocol).encode())  # with earlier runs
    console.print(f"results in {out}")
    return 0


def _aggregate(entry: dict[str, Any]) -> None:
    """A case's phases as mean ± spread over its seeds (`spread.across_seeds`)."""
    from robot_agent.training.spread import across_seeds

    per_seed = list(entry["seeds"].values())
    for phase in ("untrained", "train", "trained"):
        entry[phase] = across_seeds([s[phase] for s in per_seed if s.get(phase, {}).get("rounds")])
    first = per_seed[0]
    entry.update({k: first[k] for k in ("learner", "kalman", "n_robots") if k in first})


def _pm(s: dict[str, Any], key: str, fmt: str) -> str:
    """``mean ± sd`` of a figure across seeds (just the figure for one seed)."""
    value = s.get(key)
    if value is None:
        return "–"
    text = format(value, fmt)
    if s.get("seeds", 1) > 1:
        text += " ± " + format(s.get(f"{key}_sd", 0.0), fmt)
    return text


def _row(s: dict[str, Any]) -> list[str]:
    ratio = s.get("steps_over_optimal_median")
    planned = s.get("planned_share", 0.0)
    return [str(s.get("seeds", 1)), str(s["rounds"]), _pm(s, "steps_mean", ",.0f"), _pm(s, "steps_median", ",.0f"),
            _pm(s, "steps_p90", ",.0f"), _pm(s, "success_rate", ".1%"), _pm(s, "avg_reward_mean", ".2f"),
            "–" if ratio is None else _pm(s, "steps_over_optimal_median", ".1f"),
            "–" if not planned else _pm(s, "planned_share", ".1%")]


# "planned": the share of steps whose joint push the leader's planner chose (§2.5)
_COLUMNS = ("seeds", "rounds", "steps mean", "median", "p90", "success", "avg reward", "÷ optimal", "planned")


def results_table(title: str, summaries: dict[str, dict[str, Any]], thesis: dict[str, str] | None = None) -> Table:
    """The phases of every case, mean ± sd over seeds."""
    table = Table(title=title)
    for col in ("case", "phase", *_COLUMNS):
        table.add_column(col, justify="left" if col in ("case", "phase") else "right", no_wrap=col == "case")
    if thesis:
        table.add_column("thesis", style="dim")
    for label, summary in summaries.items():
        for phase in PHASES:
            s = summary.get(phase, {})
            if not s.get("rounds"):
                continue
            row = [label, phase, *_row(s)]
            if thesis:
                row.append(thesis.get(label, "") if phase == "untrained" else "")
            table.add_row(*row)
    return table


def results_markdown(summaries: dict[str, dict[str, Any]], thesis: dict[str, str] | None, protocol: Any,
                     seeds: Sequence[int]) -> str:
    """The same table as Markdown, for the README's results section."""
    head = ["learner", "phase", *_COLUMNS] + (["thesis"] if thesis else [])
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join("---" if i < 2 or h == "thesis" else "---:"
                                                           for i, h in enumerate(head)) + "|"]
    for label, summary in summaries.items():
        for phase in PHASES:
            s = summary.get(phase, {})
            if s.get("rounds"):
                row = [label, phase, *_row(s)] + ([thesis.get(label, "") if phase == "untrained" else ""]
                                                  if thesis else [])
                lines.append("| " + " | ".join(row) + " |")
    lines += ["", f"{protocol.untrained} untrained, {protocol.train} training and {protocol.trained} trained rounds "
              f"per seed; seeds {', '.join(map(str, seeds))}; mean ± sample standard deviation over seeds."]
    return "\n".join(lines) + "\n"


def comparison_markdown(summaries: dict[str, dict[str, Any]], protocol: Any) -> str:
    """The README's comparison table: every learner on the same seeded layouts."""
    lines = ["| learner | steps before (median) | steps after (median) | reached after | avg reward after | "
             "steps ÷ optimal after (median) |",
             "|---|---:|---:|---:|---:|---:|"]
    for label, s in summaries.items():
        u, t = s["untrained"], s["trained"]
        ratio = "–" if t.get("steps_over_optimal_median") is None else _pm(t, "steps_over_optimal_median", ".1f")
        lines.append(f"| {label} | {_pm(u, 'steps_median', '.0f')} | {_pm(t, 'steps_median', '.0f')} | "
                     f"{_pm(t, 'success_rate', '.0%')} | {_pm(t, 'avg_reward_mean', '.3f')} | {ratio} |")
    optimal = next((s["trained"].get("optimal_median") for s in summaries.values()
                    if s["trained"].get("optimal_median")), None)
    lines.append("")
    lines.append(f"{protocol.untrained} untrained, {protocol.train} training and {protocol.trained} trained rounds; "
                 f"median optimal round: {optimal:.0f} steps." if optimal else "")
    return "\n".join(lines) + "\n"


def _bounds(cases: Sequence[tuple[str, Any, Any]], protocol: Any, seeds: Sequence[int], out: Path,
            limit: int | None, quiet: bool) -> dict[tuple[str, int], list[int | None]]:
    """The optimal-planner bound of the evaluation layouts (the first ``limit``, or all), per
    world configuration and seed, cached in ``out/optimal.json``."""
    from dataclasses import replace

    from rich.progress import Progress

    from robot_agent.training.optimal import layout_bounds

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


def _rounds(path: Path) -> dict[str, list[Any]]:
    from robot_agent.training.trainer import RoundResult

    per: dict[str, list[Any]] = {"untrained": [], "train": [], "trained": []}
    with path.open() as fh:
        for row in csv.DictReader(fh):
            per[row["phase"]].append(RoundResult(int(row["round"]), int(row["steps"]), row["reached"] == "1",
                                                 float(row["reward_sum"]), int(row["blocked"]),
                                                 planned=int(row.get("planned") or 0)))
    return per


def _write_figures(out: Path, labels: Sequence[str], which: str, shown: dict[str, dict[str, Any]]) -> None:
    """Per case: density of steps and reward before/after training over its seeds (Fig 4.3/4.4)
    and the learning curve (Fig 4.5/4.6); across cases: after training (Fig 4.11/4.12) and the
    learning curves; for a sweep, the effect of the parameter."""
    from robot_agent.training.plots import (density_figure, learning_curves_figure, plots_available,
                                            sweep_figure)
    from robot_agent.training.runner import case_dir

    if not plots_available():
        console.print("[yellow]matplotlib not installed (extra 'plots'): skipping figures[/]")
        return
    pooled: dict[str, dict[str, list[Any]]] = {}
    curves: dict[str, list[list[Any]]] = {}
    for label in labels:
        folder = case_dir(out, label)
        runs = [_rounds(p) for p in sorted(folder.glob("seed*/rounds.csv"))]
        if not runs:
            continue
        pooled[label] = {ph: [r for run in runs for r in run[ph]] for ph in ("untrained", "trained")}
        curves[label] = [run["train"] for run in runs]
        for metric, tag in (("steps", "steps"), ("average_reward", "reward")):
            density_figure({"before training": pooled[label]["untrained"], "after training": pooled[label]["trained"]},
                           metric, f"{label}: before vs after training ({len(runs)} seeds)",
                           folder / f"density_{tag}.png")
        learning_curves_figure({label: curves[label]}, folder / "learning_curve.png")
    for metric, tag in (("steps", "steps"), ("average_reward", "reward")):
        density_figure({lbl: p["trained"] for lbl, p in pooled.items()}, metric, "after training, all cases",
                       out / f"compare_{tag}.png")
    learning_curves_figure(curves, out / "learning_curves.png")
    if which == "sweep" and shown:
        param = next(iter(shown)).split(" ", 1)[1].split("=")[0]
        series: dict[str, list[dict[str, float]]] = {}
        values: list[str] = []
        for label, s in shown.items():
            learner, setting = label.split(" ", 1)
            value = setting.split("=", 1)[1]
            if value not in values:
                values.append(value)
            series.setdefault(learner, []).append(s["trained"])
        sweep_figure(param, values, series, out / "sweep.png")


def add_experiment_command(sub: Any, world_opts: Callable[..., None],
                           world_of: Callable[[argparse.Namespace], Any]) -> None:
    ex = sub.add_parser("experiment", help="thesis protocol, a comparison, a parameter sweep or a study")
    ex.add_argument("which", choices=["thesis", "compare", "sweep", "p_threshold", "detection_radius", "forces",
                                      "robots"])
    ex.add_argument("param", nargs="?", help="sweep: PARAM=V1,V2,… (a learner or world parameter)")
    ex.add_argument("--learners", default=None,
                    help="thesis: default independent,team,sqkf,sqkf+planner,sequential; compare: all eleven; sweep: sqkf")
    ex.add_argument("--learner-config", metavar="FILE.json",
                    help="learner parameters: {field: value} for every learner, {\"sqkf\": {…}} for one")
    ex.add_argument("--seeds", help="seeds to run, e.g. 0,1,2 or 0-4 (thesis and sweep: 0,1,2; others: 0)")
    ex.add_argument("--untrained", type=int, default=None, help="default 500 (compare: 100)")
    ex.add_argument("--train", type=int, default=None, help="default 10000 (compare: 1000)")
    ex.add_argument("--trained", type=int, default=None, help="default 500 (compare: 100)")
    ex.add_argument("--optimal", type=int, nargs="?", const=0, default=None, metavar="N",
                    help="also compute the optimal-planner bound of the first N evaluation layouts of each seed "
                         "(all without N; always on for compare)")
    ex.add_argument("--checkpoint-every", type=int, default=1000)
    ex.add_argument("--jobs", type=int, default=2)
    ex.add_argument("--out", default="results")
    ex.add_argument("--quiet", action="store_true")
    world_opts(ex, seed=None)
    ex.set_defaults(func=lambda a: _checked(a, world_of))


def _checked(args: argparse.Namespace, world_of: Callable[[argparse.Namespace], Any]) -> int:
    if args.which == "sweep" and not args.param:
        raise ValueError("experiment sweep: give PARAM=V1,V2,… (e.g. learning_rate=0.8,0.3,0.1,0.05)")
    if args.which != "sweep" and args.param:
        raise ValueError(f"experiment {args.which}: takes no {args.param!r} (PARAM=… is for sweep)")
    return cmd_experiment(args, world_of)
