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
import importlib
import logging
import sys
from typing import Any, Callable, NoReturn, Sequence

__all__ = ["COMMANDS", "main", "build_parser"]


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


class _VersionAction(argparse.Action):
    """``--version``, looked up only when asked: reading the package metadata costs every process
    that starts (a robot, an env) tens of milliseconds of CPU."""

    def __init__(self, option_strings: Sequence[str], dest: str = argparse.SUPPRESS, **kwargs: Any) -> None:
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, **kwargs)

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: Any,
                 option_string: str | None = None) -> None:
        print(f"sqkf {_version()}")
        parser.exit()


_OBSERVER = "observer.command:add_observer_commands"
_TRAINING = "learning.commands.training:add_training_commands"
_SITE = "transport.command:add_site_commands"
# Each sub-command's name and the package function that adds it, so that a process builds only the
# parser it runs: a robot or an env does not import the experiment's code to read its options
# (tests/unit/test_cli_help.py keeps the table in step with what the functions add).
COMMANDS: dict[str, str] = {
    "experiment": "learning.commands.experiment:add_experiment_command",
    "train": _TRAINING, "evaluate": _TRAINING, "demo": _TRAINING,
    "env": "env_service.command:add_env_command",
    "security": _SITE, "router": _SITE,
    "robot": "robot_agent.command:add_robot_command",
    "first-version": "first_version.command:add_first_version_command",
    "pioneer-emulator": "pioneer.command:add_pioneer_command",
    "run": "sqkf.run:add_run_command",
    "monitor": _OBSERVER, "record": _OBSERVER, "replay": _OBSERVER, "topic": _OBSERVER, "info": _OBSERVER,
    "bridge": _OBSERVER, "render": _OBSERVER,
    "vision": "vision_service.command:add_vision_command",
}


def _adder(path: str) -> Callable[[Any], None]:
    module, name = path.split(":")
    return getattr(importlib.import_module(module), name)


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """Every package's own sub-commands, gathered; given a ``command`` of `COMMANDS`, only the
    package that adds it (each imports its process code only when run)."""
    p = Parser(prog="sqkf", description=DESCRIPTION)
    p.add_argument("--version", action=_VersionAction, help="show the version and exit")
    sub = p.add_subparsers(dest="command", required=True, parser_class=Parser)
    paths = [COMMANDS[command]] if command in COMMANDS else dict.fromkeys(COMMANDS.values())
    for path in paths:
        _adder(path)(sub)
    _add_log_level(p)
    return p


def _command_of(argv: Sequence[str]) -> str | None:
    """The sub-command a command line names: its first word, since ``sqkf`` itself takes only
    ``-h`` and ``--version`` (anything else builds every parser, for the help or the error)."""
    return argv[0] if argv and not argv[0].startswith("-") else None


def main(argv: Sequence[str] | None = None) -> int:
    from transport.signals import exit_code, is_stop, received, settle, stopped_line

    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser(_command_of(argv)).parse_args(argv)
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
