"""How a command names its learner: ``--learner`` (a kind or a named reading of
`learning.training.variants`), ``--learner-config`` and ``--arbitrate``, and the
`LearnerConfig` they make."""

from __future__ import annotations

import argparse
from typing import Any

__all__ = ["LEARNERS", "DEFAULT_LEARNER", "learner_opts", "learner_from_args", "overrides_from_args"]

# every learner `--learner` accepts: the kinds and the named readings of `learning.training.variants`
# (written out so that `--help` need not load the learners; a test holds the two to each other)
LEARNERS = ("independent", "team", "sqkf", "hysteretic", "lenient", "distributed", "vdn", "iqkf", "sqkf+planner",
            "sqkf-state", "sequential", "sqkf-eta0.2", "sqkf-annealed", "sqkf+planner-annealed",
            "sqkf+planner-mapped")
# one default for `sqkf run`, `train` and `robot`: SQKF with §2.5's arbitrator and the leader's planner
# (Fig 2.1's top level), the reading that reproduces the thesis's result
DEFAULT_LEARNER = "sqkf+planner"


def learner_opts(sp: argparse._ActionsContainer) -> None:
    sp.add_argument("--learner-config", metavar="FILE.json",
                    help="learner parameters: {field: value}, or {\"sqkf\": {…}} for one learner "
                         "(the README's commands)")


def learner_from_args(args: argparse.Namespace, n_robots: int, **overrides: Any) -> Any:
    """The learner the command line names: its variant, then ``--learner-config``, then ``--arbitrate``,
    then ``overrides``."""
    from learning.training.variants import learner_config, read_learner_config

    if getattr(args, "arbitrate", False):
        overrides = {"arbitrate": True, **overrides}
    return learner_config(args.learner, n_robots, read_learner_config(getattr(args, "learner_config", None)),
                          **overrides)


def overrides_from_args(args: argparse.Namespace) -> dict[str, Any]:
    """The learner fields the command line sets explicitly (over the parameters of loaded tables)."""
    from learning.training.variants import given_fields, read_learner_config

    over = given_fields(read_learner_config(getattr(args, "learner_config", None)), args.learner)
    if getattr(args, "arbitrate", False):
        over["arbitrate"] = True
    return over
