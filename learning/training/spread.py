"""A learner's phase summaries across seeds (thesis §4.3's figures come from one run; single
seeds differ by hundreds of steps here, so the experiments report mean ± spread)."""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np

__all__ = ["across_seeds", "SPREAD_SUFFIXES"]

SPREAD_SUFFIXES = ("_sd", "_min", "_max")


def across_seeds(per_seed: Sequence[Mapping[str, Any]]) -> dict[str, float]:
    """Every numeric figure the phase summaries share: its mean over seeds, and under
    ``<name>_sd`` (sample standard deviation; 0 for one seed), ``_min`` and ``_max``
    its spread. ``rounds`` and ``seeds`` count what was pooled."""
    if not per_seed:
        return {"rounds": 0, "seeds": 0}
    shared = set.intersection(*(set(k for k, v in s.items() if isinstance(v, (int, float))) for s in per_seed))
    out: dict[str, float] = {"seeds": len(per_seed)}
    for key in sorted(shared - {"rounds", "seeds"}):
        vals = np.array([float(s[key]) for s in per_seed])
        out[key] = float(vals.mean())
        out[f"{key}_sd"] = float(vals.std(ddof=1)) if len(vals) > 1 else 0.0
        out[f"{key}_min"], out[f"{key}_max"] = float(vals.min()), float(vals.max())
    out["rounds"] = int(sum(int(s.get("rounds", 0)) for s in per_seed))
    return out
