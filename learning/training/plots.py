"""Figures of the thesis experiment (density plots of Fig 3.32/3.33/4.3/4.4/4.11/4.12,
learning curves of Fig 4.5/4.6). Needs the optional ``plots`` extra (matplotlib)."""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from learning.training.trainer import RoundResult

__all__ = ["plots_available", "density_figure", "learning_curve_figure", "learning_curves_figure", "sweep_figure"]


def plots_available() -> bool:
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return False
    return True


def _pyplot():  # type: ignore[no-untyped-def]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _density(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    from scipy.stats import gaussian_kde

    lo, hi = float(values.min()), float(values.max())
    if hi - lo < 1e-9:
        lo, hi = lo - 1, hi + 1
    grid = np.linspace(lo, hi, 200)
    if np.ptp(values) < 1e-9:
        return grid, np.where(np.abs(grid - values[0]) < (hi - lo) / 200, 1.0, 0.0)
    return grid, gaussian_kde(values)(grid)


def density_figure(series: Mapping[str, Sequence[RoundResult]], metric: str, title: str, path: Path) -> None:
    """Probability density of ``metric`` ('steps' or 'average_reward') per labelled phase."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    for label, results in series.items():
        if not results:
            continue
        vals = np.array([getattr(r, metric) for r in results], dtype=np.float64)
        grid, dens = _density(vals)
        ax.plot(grid, dens, label=f"{label} (median {np.median(vals):.3g})")
    ax.set_xlabel("steps per round" if metric == "steps" else "average global reward per round")
    ax.set_ylabel("probability density")
    ax.set_title(title)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def learning_curve_figure(results: Sequence[RoundResult], path: Path, rounds: int = 1000, window: int = 20) -> None:
    """Steps and average reward per round over the first ``rounds`` training rounds (Fig 4.5/4.6)."""
    learning_curves_figure({"": [results]}, path, rounds, window)


def _smoothed(vals: np.ndarray, window: int) -> np.ndarray:
    return np.convolve(vals, np.ones(window) / window, mode="valid") if len(vals) >= window else vals


def learning_curves_figure(curves: Mapping[str, Sequence[Sequence[RoundResult]]], path: Path, rounds: int = 1000,
                           window: int = 20) -> None:
    """Fig 4.5/4.6 per labelled learner: steps and average reward per training round, a
    ``window``-round mean over the first ``rounds`` rounds; with several seeds the line is
    their mean and the band spans the lowest to the highest seed."""
    plt = _pyplot()
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for label, per_seed in curves.items():
        per_seed = [list(r)[:rounds] for r in per_seed if len(r)]
        if not per_seed:
            continue
        n = min(len(r) for r in per_seed)
        for ax, metric in ((a1, "steps"), (a2, "average_reward")):
            raw = np.array([[float(getattr(x, metric)) for x in r[:n]] for r in per_seed])
            if len(per_seed) == 1:
                ax.plot(np.arange(n), raw[0], lw=0.5, alpha=0.4)
            sm = np.array([_smoothed(v, window) for v in raw])
            x = np.arange(sm.shape[1]) + (n - sm.shape[1])
            seeds = f", {len(per_seed)} seeds" if len(per_seed) > 1 else ""
            line, = ax.plot(x, sm.mean(axis=0), lw=1.5, label=f"{label + ': ' if label else ''}{window}-round mean{seeds}")
            if len(per_seed) > 1:
                ax.fill_between(x, sm.min(axis=0), sm.max(axis=0), color=line.get_color(), alpha=0.2)
    a1.set_ylabel("steps per round")
    a2.set_ylabel("average global reward")
    a2.set_xlabel("training round")
    a1.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def sweep_figure(param: str, values: Sequence[str], series: Mapping[str, Sequence[Mapping[str, float]]],
                 path: Path) -> None:
    """A parameter's effect after training: per learner, the mean over seeds (error bars: the
    lowest and highest seed) of steps per round, success rate and average reward, by value."""
    plt = _pyplot()
    try:
        xs = np.array([float(v) for v in values])
        log = bool(np.all(xs > 0) and xs.max() / xs.min() >= 10)
    except ValueError:
        xs, log = np.arange(len(values), dtype=float), False
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
    for ax, (key, label) in zip(axes, (("steps_mean", "steps per round (mean)"), ("success_rate", "success"),
                                       ("avg_reward_mean", "average global reward"))):
        for learner, spreads in series.items():
            mean = np.array([s.get(key, np.nan) for s in spreads])
            lo = mean - np.array([s.get(f"{key}_min", np.nan) for s in spreads])
            hi = np.array([s.get(f"{key}_max", np.nan) for s in spreads]) - mean
            ax.errorbar(xs, mean, yerr=[lo, hi], marker="o", capsize=3, label=learner)
        if log:
            ax.set_xscale("log")
        ax.set_xticks(xs, values)
        ax.set_xticks([], minor=True)  # a log axis's own minor labels would overprint the values
        ax.set_xlabel(param)
        ax.set_title(label, fontsize=10)
    axes[0].legend(fontsize=8)
    fig.suptitle(f"after training, by {param}", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
