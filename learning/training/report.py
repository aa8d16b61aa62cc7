"""An experiment's report: each case's phases as mean ± spread over seeds, as a console table
and as the Markdown of the results and comparison tables (docs/results.md, docs/marl.md), and the thesis's figures
(densities Fig 4.3/4.4, 4.11/4.12; learning curves Fig 4.5/4.6; a sweep's sensitivity)."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any, Sequence

from rich.table import Table

__all__ = ["aggregate", "results_table", "results_markdown", "comparison_markdown", "read_rounds", "write_figures",
           "PHASES"]

PHASES = ("untrained", "trained")


def aggregate(entry: dict[str, Any]) -> None:
    """A case's phases as mean ± spread over its seeds (`spread.across_seeds`)."""
    from learning.training.spread import across_seeds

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
    """The same table as Markdown, for the results page (docs/results.md)."""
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
    """The comparison table (docs/marl.md): every learner on the same seeded layouts."""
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


def read_rounds(path: Path) -> dict[str, list[Any]]:
    from learning.training.trainer import RoundResult

    per: dict[str, list[Any]] = {"untrained": [], "train": [], "trained": []}
    with path.open() as fh:
        for row in csv.DictReader(fh):
            per[row["phase"]].append(RoundResult(int(row["round"]), int(row["steps"]), row["reached"] == "1",
                                                 float(row["reward_sum"]), int(row["blocked"]),
                                                 planned=int(row.get("planned") or 0)))
    return per


def write_figures(out: Path, labels: Sequence[str], which: str, shown: dict[str, dict[str, Any]]) -> bool:
    """Per case: density of steps and reward before/after training over its seeds (Fig 4.3/4.4)
    and the learning curve (Fig 4.5/4.6); across cases: after training (Fig 4.11/4.12) and the
    learning curves; for a sweep, the effect of the parameter. False without matplotlib."""
    from learning.training.plots import (density_figure, learning_curves_figure, plots_available,
                                            sweep_figure)
    from learning.training.runner import case_dir

    if not plots_available():
        return False
    pooled: dict[str, dict[str, list[Any]]] = {}
    curves: dict[str, list[list[Any]]] = {}
    for label in labels:
        folder = case_dir(out, label)
        runs = [read_rounds(p) for p in sorted(folder.glob("seed*/rounds.csv"))]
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
    return True
