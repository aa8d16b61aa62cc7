"""Named learner variants and parameter studies (thesis §3.5.3, §4.3), and the learner
parameters a user gives in a file (``--learner-config``)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from protocol.config_files import read_config_file
from world.config import WorldConfig
from learning.learners import LearnerConfig
from learning.learners.config import LEARNER_KINDS, checked_config

__all__ = ["VARIANTS", "learner_config", "read_learner_config", "given_fields", "STUDIES", "Study", "study_cases"]

_ANNEALED: dict[str, Any] = {"sqkf_tau0": 0.99, "sqkf_tau_decay": 0.999, "sqkf_tau_per_round": False,
                              "sqkf_tau_min": 0.1}

# name → LearnerConfig overrides. "sqkf" is the reading that reproduces Chapter 4 (docs/
# architecture.md §8); "sqkf-state" is §4.2.2 read literally, with Chapter 3's
# η and §4.2.1's τ schedule (the reading that learns to stall); "sequential" drops the filter;
# "sqkf+planner" puts §2.5's arbitrator and the leader's planner above the learners.
VARIANTS: dict[str, dict[str, Any]] = {
    **{kind: {"kind": kind} for kind in LEARNER_KINDS},  # every learner under its own name; then the readings:
    "sqkf": {"kind": "sqkf", "kalman": True},
    "sqkf+planner": {"kind": "sqkf", "kalman": True, "arbitrate": True},  # §2.5's switch to the leader's planner
    "sqkf-state": {"kind": "sqkf", "kalman": True, "kalman_index": "state", "learning_rate": 0.8,
                   "sqkf_tau0": 0.99, "sqkf_tau_decay": 0.999, "sqkf_tau_per_round": True, "kalman_min_var": 1e-9},
    "sequential": {"kind": "sqkf", "kalman": False},
    # η = 0.2: in §4.3's world, whose obstacles come and go, both phases within the thesis's figures
    "sqkf-eta0.2": {"kind": "sqkf", "kalman": True, "learning_rate": 0.2},
    # §4.2.1's τ read over the whole run: 0.99, ×0.999 every step, never restarted (floored at 0.1), so a
    # trained team chooses almost greedily; with the planner it is the reading nearest the optimal bound
    "sqkf-annealed": {"kind": "sqkf", "kalman": True, **_ANNEALED},
    "sqkf+planner-annealed": {"kind": "sqkf", "kalman": True, "arbitrate": True, **_ANNEALED},
    # and §2.5's open points read by experiment (docs/results.md): the leader plans around every obstacle
    # sensed this round, and ε_m lies above the longest step a push makes (√20), so a team pushing the
    # box back and forth is caught too
    "sqkf+planner-mapped": {"kind": "sqkf", "kalman": True, "arbitrate": True, **_ANNEALED,
                            "plan_obstacles": "remembered", "plan_eps": 5.0},
}  # "iqkf" is independent Q learning from the Kalman-filtered reward (an ablation)


def learner_config(variant: str, n_robots: int, given: Mapping[str, Any] | None = None,
                   **overrides: Any) -> LearnerConfig:
    """The variant's parameters, then those ``given`` (a `read_learner_config` dict: its plain
    fields for every learner, its ``{variant: {...}}`` entries for that variant), then ``overrides``."""
    if variant not in VARIANTS:
        raise ValueError(f"learner: unknown learner {variant!r}; choose from {sorted(VARIANTS)}")
    return checked_config(given, variant, {"n_robots": n_robots, **VARIANTS[variant],
                                           **given_fields(given, variant), **overrides})


def given_fields(given: Mapping[str, Any] | None, variant: str) -> dict[str, Any]:
    """What a `read_learner_config` dict sets for ``variant``: its plain fields, then its entry."""
    given = given or {}
    shared = {k: v for k, v in given.items() if k not in VARIANTS and k != "__file__"}
    return {**shared, **given.get(variant, {})}


def read_learner_config(path: str | Path | None) -> dict[str, Any]:
    """A ``--learner-config`` file: a JSON object of `LearnerConfig` fields for every learner,
    and optionally ``{"<variant>": {fields}}`` for one (e.g. ``{"sqkf": {"learning_rate": 0.2}}``)."""
    if path is None:
        return {}
    data = read_config_file(path, "--learner-config")
    for name in VARIANTS:
        if name in data and not isinstance(data[name], dict):
            raise ValueError(f"--learner-config {path}: {name!r} must hold an object of that learner's fields")
    return {**data, "__file__": f"--learner-config {path}"}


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
