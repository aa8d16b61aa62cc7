"""Figures of the thesis experiment (density plots of Fig 3.32/3.33/4.3/4.4/4.11/4.12,
learning curves of Fig 4.5/4.6). Needs the optional ``plots`` extra (matplotlib)."""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from robot_agent.training.trainer import RoundResult

__all__ = ["plots_available", "density_figure", "learning_curve_figure"]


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
    plt = _pyplot()
    res = list(results)[:rounds]
    steps = np.array([r.steps for r in res], dtype=np.float64)
    avg = np.array([r.average_reward for r in res])
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    x = np.arange(len(res))
    for ax, vals, label in ((a1, steps, "steps per round"), (a2, avg, "average global reward")):
        ax.plot(x, vals, lw=0.5, alpha=0.5)
        if len(vals) >= window:
            ax.plot(x[window - 1:], np.convolve(vals, np.ones(window) / window, mode="valid"), lw=1.5,
                    label=f"{window}-round mean")
            ax.legend()
        ax.set_ylabel(label)
    a2.set_xlabel("training round")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
