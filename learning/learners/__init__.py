"""The learners behind one interface (`Learner`): the thesis's three and the extra tabular
ones, each looked up by name and imported only when made, with the arithmetic it asks for
(`learning.learners.kernels`: compiled, or plain in a robot process)."""

from __future__ import annotations

import importlib
from typing import Any

import numpy as np

from learning.learners.base import Learner
from learning.learners.config import LEARNER_KINDS, LearnerConfig

__all__ = ["Learner", "LearnerConfig", "LEARNER_CLASSES", "learner_class", "make_learner", "make_team", "team_seeds",
           "LEARNER_KINDS"]

# every kind of `LearnerKind`, as "module:Class" (a new learner: its module, its kind, and a line here)
LEARNER_CLASSES: dict[str, str] = {
    "independent": "learning.learners.independent:IndependentQ",
    "team": "learning.learners.team:TeamQ",
    "sqkf": "learning.learners.sqkf:SQKF",
    "hysteretic": "learning.learners.cooperative:HystereticQ",
    "lenient": "learning.learners.cooperative:LenientQ",
    "distributed": "learning.learners.cooperative:DistributedQ",
    "vdn": "learning.learners.vdn:VDN",
    "iqkf": "learning.learners.cooperative:IndependentKalmanQ",
}


def learner_class(kind: str) -> type[Learner]:
    """The class of the learner ``kind``, imported now."""
    module, _, name = LEARNER_CLASSES[kind].partition(":")
    return getattr(importlib.import_module(module), name)


def make_learner(config: LearnerConfig, position: int, seed: int | np.random.SeedSequence,
                 kernels: str = "compiled") -> Learner:
    """The learner of the robot at ``position``, on the ``kernels`` arithmetic."""
    return learner_class(config.kind)(config, position, seed, kernels)


def team_seeds(config: LearnerConfig, seed: int) -> list[np.random.SeedSequence]:
    """Per-robot seeds; team Q shares one seed so every copy explores identically (§3.5.1)."""
    root = np.random.SeedSequence(seed)
    if config.kind == "team":
        return [np.random.SeedSequence(seed, spawn_key=(0,))] * config.n_robots
    return root.spawn(config.n_robots)


def make_team(config: LearnerConfig, seed: int, kernels: str = "compiled") -> list[Learner]:
    """One learner per robot, seeded from ``seed`` (VDN's share one mixer: centralised training)."""
    if config.kind == "vdn":
        from learning.learners.vdn import VDN, VDNMixer

        mixer = VDNMixer()
        return [VDN(config, i, s, kernels, mixer=mixer) for i, s in enumerate(team_seeds(config, seed))]
    return [make_learner(config, i, s, kernels) for i, s in enumerate(team_seeds(config, seed))]


def __getattr__(name: str) -> Any:
    """The learner classes by their own names (``from learning.learners import SQKF``), imported when asked for."""
    for spec in LEARNER_CLASSES.values():
        module, _, cls = spec.partition(":")
        if cls == name:
            return getattr(importlib.import_module(module), cls)
    if name == "VDNMixer":
        return importlib.import_module("learning.learners.vdn").VDNMixer
    raise AttributeError(f"module 'learning.learners' has no attribute {name!r}")
