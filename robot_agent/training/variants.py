"""Named learner variants and parameter studies (thesis §3.5.3, §4.3)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from env_service.config import WorldConfig
from robot_agent.learners import LearnerConfig

__all__ = ["VARIANTS", "learner_config", "STUDIES", "Study", "study_cases"]

# name → LearnerConfig overrides. "sequential" is SQKF without the Kalman filter (ablation).
VARIANTS: dict[str, dict[str, Any]] = {
    "independent": {"kind": "independent"},
    "team": {"kind": "team"},
    "sqkf": {"kind": "sqkf", "kalman": True},
    "sequential": {"kind": "sqkf", "kalman": False},
    "hysteretic": {"kind": "hysteretic"},
    "lenient": {"kind": "lenient"},
    "distributed": {"kind": "distributed"},
    "vdn": {"kind": "vdn"},
    "iqkf": {"kind": "iqkf"},  # independent Q learning from the Kalman-filtered reward (ablation)
}


def learner_config(variant: str, n_robots: int, **overrides: Any) -> LearnerConfig:
    if variant not in VARIANTS:
        raise ValueError(f"learner: unknown learner {variant!r}; choose from {sorted(VARIANTS)}")
    return LearnerConfig(n_robots=n_robots, **{**VARIANTS[variant], **overrides})


@dataclass(frozen=True)
class Study:
    """One parameter study: cases of (label, learner variant, world overrides, learner overrides)."""

    name: str
    figure: str
    cases: tuple[tuple[str, str, dict[str, Any], dict[str, Any]], ...] = field(default_factory=tuple)


STUDIES: dict[str, Study] = {
    "p_threshold": Study("p_threshold", "Fig 3.27", tuple(
        (f"P_threshold={p}", "team", {"max_steps": 3000}, {"p_threshold": p}) for p in (0.0, 0.3, 0.6))),
    "detection_radius": Study("detection_radius", "Fig 3.28", tuple(
        (f"R={r}", "team", {"detection_radius": float(r)}, {}) for r in (92, 132, 222))),
    "forces": Study("forces", "Fig 3.29", (
        ("F=10,10,10", "team", {"forces": (10.0, 10.0, 10.0)}, {}),
        ("F=5,10,15", "team", {"forces": (5.0, 10.0, 15.0)}, {}),
        ("F=15,15,15", "team", {"forces": (15.0, 15.0, 15.0)}, {}),
    )),
    "robots": Study("robots", "Fig 3.30", (
        ("team Q, 3 robots", "team", {"n_robots": 3}, {}),
        ("team Q, 5 robots", "team", {"n_robots": 5}, {}),
        ("SQKF, 3 robots", "sqkf", {"n_robots": 3}, {}),
        ("SQKF, 5 robots", "sqkf", {"n_robots": 5}, {}),
    )),
}


def study_cases(name: str, base: WorldConfig) -> list[tuple[str, WorldConfig, LearnerConfig]]:
    if name not in STUDIES:
        raise ValueError(f"study: unknown study {name!r}; choose from {sorted(STUDIES)}")
    out = []
    for label, variant, world_over, learner_over in STUDIES[name].cases:
        world = base.model_copy(update=world_over)
        world = WorldConfig(**world.model_dump())  # re-validate the combination
        out.append((label, world, learner_config(variant, world.n_robots, **learner_over)))
    return out
