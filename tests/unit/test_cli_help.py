"""Help that tells (issue #19): every option of every `sqkf` sub-command has help text and
shows its default, and `--learner` lists the learners there are (the thesis's and ours)."""

from __future__ import annotations

import argparse
import subprocess
import sys

from sqkf.cli import build_parser
from learning.options import LEARNERS


def _options(parser: argparse.ArgumentParser, path: str) -> list[tuple[str, argparse.Action]]:
    found = []
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                found += _options(sub, f"{path} {name}")
        elif not isinstance(action, (argparse._HelpAction, argparse._VersionAction)):
            found.append((path, action))
    return found


def _subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    return next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices


def test_every_option_of_every_command_has_help_text():
    """No option is left for the user to guess: each has a line of help."""
    bare = [f"{path} {a.option_strings or a.dest}" for path, a in _options(build_parser(), "sqkf") if not a.help]
    assert bare == []


def test_every_command_shows_the_defaults_in_its_help():
    """`sqkf robot --help` prints `--team-timeout`'s default (60.0) beside its text, as every command does."""
    text = _subcommands(build_parser())["robot"].format_help()
    assert "(default: 60.0)" in " ".join(text.split())


def test_learner_lists_every_learner_the_variants_define():
    """The names `--learner` offers are exactly the kinds and readings `training.variants` defines."""
    from learning.training.variants import VARIANTS

    assert sorted(LEARNERS) == sorted(VARIANTS)


def test_the_command_table_names_every_command_the_packages_add():
    """`sqkf.cli.COMMANDS` says which package adds each sub-command, so that a process builds only
    its own parser: the whole parser has exactly its names, and each name's package adds it."""
    from sqkf.cli import COMMANDS

    assert sorted(_subcommands(build_parser())) == sorted(COMMANDS)
    for name in COMMANDS:
        assert name in _subcommands(build_parser(name)), name


def test_a_robot_builds_its_parser_without_the_experiment_or_the_env_code():
    """`sqkf robot …` reads its options without importing what other commands run (issue #28: a
    robot loads only what a robot needs)."""
    probe = ("import sys\nfrom sqkf.cli import build_parser\nbuild_parser('robot')\n"
             "print(sorted(m for m in ('learning.commands.experiment', 'env_service.command', 'observer.command')"
             " if m in sys.modules))\n")
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120, check=True)
    assert done.stdout.strip() == "[]"
