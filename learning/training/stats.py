"""Summary statistics of a phase of rounds (thesis §4.3: steps per round and average
global reward per round), pure functions over `RoundResult` lists."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from learning.training.trainer import RoundResult

__all__ = ["phase_summary", "ROUND_COLUMNS", "round_rows"]

ROUND_COLUMNS = ("phase", "round", "steps", "reached", "reward_sum", "average_reward", "blocked", "planned")


def phase_summary(results: Sequence[RoundResult], bounds: Sequence[int | None] | None = None) -> dict[str, float]:
    """Mean, median and p90 of steps per round, success rate, mean average reward, the share of
    steps the leader's planner chose (§2.5); with the
    rounds' optimal-planner ``bounds`` also the median of steps ÷ optimal (a round cut at the
    step cap counts with its cap, so the figure is a lower bound there)."""
    if not results:
        return {"rounds": 0}
    steps = np.array([r.steps for r in results], dtype=np.float64)
    avg = np.array([r.average_reward for r in results])
    extra: dict[str, float] = {}
    if bounds is not None:
        pairs = [(r.steps, b) for r, b in zip(results, bounds) if b]
        if pairs:
            extra = {"steps_over_optimal_median": float(np.median([s / b for s, b in pairs])),
                     "optimal_median": float(np.median([b for _, b in pairs])), "bounded_rounds": len(pairs)}
    return {**extra,
        "rounds": len(results),
        "steps_mean": float(steps.mean()),
        "steps_median": float(np.median(steps)),
        "steps_p90": float(np.percentile(steps, 90)),
        "success_rate": float(np.mean([r.reached for r in results])),
        "avg_reward_mean": float(avg.mean()),
        "avg_reward_median": float(np.median(avg)),
        "planned_share": float(sum(r.planned for r in results) / max(1.0, steps.sum())),
    }


def round_rows(phase: str, results: Sequence[RoundResult]) -> list[tuple[object, ...]]:
    return [(phase, i, r.steps, int(r.reached), round(r.reward_sum, 6), round(r.average_reward, 6), r.blocked,
             r.planned)
            for i, r in enumerate(results)]
