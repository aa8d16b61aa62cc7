"""The thesis's three learners behind one interface (`Learner`)."""

from __future__ import annotations

import numpy as np

from learning.learners.base import Learner
from learning.learners.config import LEARNER_KINDS, LearnerConfig
from learning.learners.cooperative import DistributedQ, HystereticQ, IndependentKalmanQ, LenientQ
from learning.learners.independent import IndependentQ
from learning.learners.sqkf import SQKF
from learning.learners.team import TeamQ
from learning.learners.vdn import VDN, VDNMixer

__all__ = ["Learner", "LearnerConfig", "IndependentQ", "TeamQ", "SQKF", "make_learner", "make_team", "team_seeds", "LEARNER_KINDS",
           "HystereticQ", "LenientQ", "DistributedQ", "IndependentKalmanQ", "VDN"]

_CLASSES: dict[str, type[Learner]] = {"independent": IndependentQ, "team": TeamQ, "sqkf": SQKF,
                                      "hysteretic": HystereticQ, "lenient": LenientQ, "distributed": DistributedQ,
                                      "vdn": VDN, "iqkf": IndependentKalmanQ}


def make_learner(config: LearnerConfig, position: int, seed: int | np.random.SeedSequence) -> Learner:
    """The learner of the robot at ``position``."""
    return _CLASSES[config.kind](config, position, seed)


def team_seeds(config: LearnerConfig, seed: int) -> list[np.random.SeedSequence]:
    """Per-robot seeds; team Q shares one seed so every copy explores identically (§3.5.1)."""
    root = np.random.SeedSequence(seed)
    if config.kind == "team":
        return [np.random.SeedSequence(seed, spawn_key=(0,))] * config.n_robots
    return root.spawn(config.n_robots)


def make_team(config: LearnerConfig, seed: int) -> list[Learner]:
    """One learner per robot, seeded from ``seed`` (VDN's share one mixer: centralised training)."""
    if config.kind == "vdn":
        mixer = VDNMixer()
        return [VDN(config, i, s, mixer=mixer) for i, s in enumerate(team_seeds(config, seed))]
    return [make_learner(config, i, s) for i, s in enumerate(team_seeds(config, seed))]
