"""``sqkf first-version``: the first-version system's agents (thesis §3.3) as processes
(argument parsing; the agents are `first_version.process`)."""

from __future__ import annotations

import argparse

from transport.options import zenoh_opts

__all__ = ["add_first_version_command"]


def _goal_switch(text: str | None) -> tuple[int, tuple[float, float]] | None:
    if not text:
        return None
    try:
        step, xy = text.split(":")
        x, y = (float(v) for v in xy.split(","))
    except ValueError:
        raise ValueError(f"--goal-switch {text!r}: expected STEP:X,Y") from None
    return int(step), (x, y)


def cmd_first_version(args: argparse.Namespace) -> int:
    from protocol.keys import DEFAULT_CONNECT, Keys
    from first_version.process import run_role

    return run_role(args.role, Keys(args.world), args.connect or [DEFAULT_CONNECT], robot_id=args.id,
                    n_robots=args.robots, seed=args.seed, max_steps=args.max_steps,
                    goal_switch=_goal_switch(args.goal_switch), search=args.search, hold=args.hold,
                    generations=args.generations, observed=args.observed)


def add_first_version_command(sub: argparse._SubParsersAction) -> None:
    fv = sub.add_parser("first-version", help="the first-version system's agents (§3.3): world, learner, assistant")
    zenoh_opts(fv)
    fv.add_argument("role", choices=["world", "learner", "assistant"], help="which agent of §3.3 to run")
    fv.add_argument("--id", type=int, default=0, help="assistant: which robot")
    fv.add_argument("--robots", type=int, default=3, help="robots in the team")
    fv.add_argument("--seed", type=int, default=0, help="seed of the layouts and the learners' draws")
    fv.add_argument("--max-steps", type=int, default=400, help="step cap of a round")
    fv.add_argument("--goal-switch", help="world: STEP:X,Y moves the goal at that step (Fig 3.11: 40:385,60)")
    fv.add_argument("--search", action="store_true", help="world: the robots first wander to find the box (§3.3.3)")
    fv.add_argument("--hold", type=float, help="world: after this many seconds without a new command the robots "
                                               "keep executing the last one (§3.3.2.2)")
    fv.add_argument("--generations", type=int, default=15, help="learner: GA generations per decision")
    fv.add_argument("--observed", action="store_true",
                    help="world: the vision agent (sqkf vision --world-size 400,400) is the world-state source")
    fv.set_defaults(func=cmd_first_version)
