"""The ``sqkf`` command: one entry point, one sub-command per job.

Each service adds its own sub-commands (``env_service.command``, ``vision_service.command``,
``observer.command``, ``robot_agent.commands``); those import their process code lazily so
``sqkf --help`` stays fast.
"""

from __future__ import annotations

from robot_agent.threads import single_thread_blas

single_thread_blas()  # before numpy loads

import argparse
import logging
import sys
from typing import Any, Sequence

from rich.console import Console

from robot_agent.commands.options import link_from_args, link_opts, world_opts, zenoh_opts

__all__ = ["main", "build_parser"]


DESCRIPTION = ("Robots that learn to push a box to a goal together (Sequential Q-learning with Kalman "
               "filtering, Wang 2008), as a distributed system over Zenoh: an env, one process per robot, a "
               "vision agent and observers. `sqkf run` runs the main job on this machine.")


class _DefaultsFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Adds the default unless the help already says what it is."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        return text if "(default" in text else super()._get_help_string(action)


class Parser(argparse.ArgumentParser):
    """Every command's parser shows each option's default beside its help."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", _DefaultsFormatter)
        super().__init__(*args, **kwargs)


LOG_FORMAT = "%(asctime)s.%(msecs)03d %(levelname)s %(name)s: %(message)s"  # one format for every process
LOG_LEVELS = ("DEBUG", "INFO", "WARNING", "ERROR")


def _add_log_level(parser: argparse.ArgumentParser) -> None:
    """``--log-level`` on every command that runs (the leaves of the sub-command tree)."""
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        parser.add_argument("--log-level", default="INFO", choices=LOG_LEVELS, type=str.upper,
                            help="least severe log lines shown on stderr (the env's INFO lines: robots joining "
                                 "and leaving, rounds ending; WARNING and above: faults)")
    for sub in subs:
        for child in dict.fromkeys(sub.choices.values()):
            _add_log_level(child)


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("sqkf")
    except PackageNotFoundError:  # run from a source tree that was never installed
        return "unknown (not installed)"


def build_parser() -> argparse.ArgumentParser:
    from env_service.command import add_env_command
    from observer.command import add_observer_commands
    from robot_agent.commands.experiment import add_experiment_command
    from robot_agent.commands.robot import add_robot_commands
    from robot_agent.commands.run import add_run_command
    from robot_agent.commands.site import add_site_commands
    from robot_agent.commands.training import add_training_commands
    from vision_service.command import add_vision_command

    p = Parser(prog="sqkf", description=DESCRIPTION)
    p.add_argument("--version", action="version", version=f"sqkf {_version()}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=Parser)
    add_experiment_command(sub)
    add_training_commands(sub)
    add_env_command(sub, zenoh_opts, link_opts, world_opts, lambda a: link_from_args(a, 1000))
    add_site_commands(sub)
    add_robot_commands(sub)
    add_run_command(sub)
    add_observer_commands(sub, zenoh_opts)
    add_vision_command(sub, zenoh_opts)
    _add_log_level(p)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=args.log_level, format=LOG_FORMAT, datefmt="%Y-%m-%dT%H:%M:%S")
    try:
        return int(args.func(args))
    except (ValueError, OSError) as exc:
        Console(width=120).print(f"[red]error:[/] {exc}")
        return 2


if __name__ == "__main__":
    sys.exit(main())
