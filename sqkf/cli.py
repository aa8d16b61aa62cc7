"""The ``sqkf`` command: one entry point, one sub-command per job.

The composition root: every package owns its sub-commands (``env_service.command``,
``robot_agent.command``, ``vision_service.command``, ``observer.command``,
``first_version.command``, ``pioneer.command``, ``learning.commands``, ``transport.command``);
this module only gathers them, with ``sqkf run`` (`sqkf.run`), the local harness's job. Each
imports its process code lazily, so ``sqkf --help`` stays fast.
"""

from __future__ import annotations

from sqkf.threads import single_thread_blas

single_thread_blas()  # before numpy loads

import argparse
import logging
import sys
from typing import Any, NoReturn, Sequence

__all__ = ["main", "build_parser"]


DESCRIPTION = ("Robots that learn to push a box to a goal together (Sequential Q-learning with Kalman "
               "filtering, Wang 2008), as a distributed system over Zenoh: an env, one process per robot, a "
               "vision agent and observers. `sqkf run` runs the main job on this machine.")


class _DefaultsFormatter(argparse.HelpFormatter):
    """Says "required" of a required option, and adds a default that is one (not an empty list, a
    flag's False or a None that means "not given") unless the help already says it."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        if action.required and action.option_strings:
            return f"{text} (required)" if "required" not in text else text
        if "default" in text or action.default in (None, [], False, argparse.SUPPRESS) or not action.option_strings:
            return text
        return f"{text} (default: %(default)s)"


class Parser(argparse.ArgumentParser):
    """Every command's parser shows each option's default beside its help."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", _DefaultsFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> NoReturn:
        """One line that names the command and the argument, not the whole usage."""
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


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
    """Every package's own sub-commands, gathered (each imports its process code only when run)."""
    from env_service.command import add_env_command
    from first_version.command import add_first_version_command
    from learning.commands.experiment import add_experiment_command
    from learning.commands.training import add_training_commands
    from observer.command import add_observer_commands
    from pioneer.command import add_pioneer_command
    from robot_agent.command import add_robot_command
    from sqkf.run import add_run_command
    from transport.command import add_site_commands
    from vision_service.command import add_vision_command

    p = Parser(prog="sqkf", description=DESCRIPTION)
    p.add_argument("--version", action="version", version=f"sqkf {_version()}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=Parser)
    for add in (add_experiment_command, add_training_commands, add_env_command, add_site_commands, add_robot_command,
                add_first_version_command, add_pioneer_command, add_run_command, add_observer_commands,
                add_vision_command):
        add(sub)
    _add_log_level(p)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    from transport.signals import exit_code, is_stop, received, settle, stopped_line

    args = build_parser().parse_args(argv)
    logging.basicConfig(level=args.log_level, format=LOG_FORMAT, datefmt="%H:%M:%S")  # a journal adds the date
    name = f"sqkf {args.command}"
    try:
        code = int(args.func(args))
    except BaseException as exc:
        if (signum := received()) is not None and is_stop(exc):  # a command that does not wait for a stop was cut where it stood
            settle()
            print(stopped_line(name, signum), file=sys.stderr, flush=True)
            return exit_code(signum)
        if not isinstance(exc, (ValueError, OSError)):
            raise
        print(f"{name}: error: {exc}", file=sys.stderr, flush=True)
        return 2
    if (signum := received()) is not None:  # a service or observer that took the signal and finished
        print(stopped_line(name, signum), file=sys.stderr, flush=True)
        return exit_code(signum)
    return code


if __name__ == "__main__":
    sys.exit(main())
