"""The command-line reference page (docs/cli.md), written from the parsers themselves.

The page is generated, never edited: ``python -m sqkf.cli_reference docs/cli.md`` rewrites it, and
tests/unit/test_docs_site.py fails when the page and the parsers disagree, as the interface table is
kept in step with the interfaces. Options are read off argparse's actions rather than its help
text, so the page does not depend on the width of the terminal that wrote it.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Iterator

from sqkf.cli import build_parser
from transport.files import atomic_write_bytes

__all__ = ["commands", "reference_markdown", "main"]

HEADER = """# Command-line reference

Every `sqkf` command, its arguments and their defaults, as the parsers define them. This page is
written by `python -m sqkf.cli_reference docs/cli.md` and a test fails when it falls out of step
with the code; [the command line](commands.md) explains how the commands behave together
(stopping, bad input, the defaults they share).
"""


def commands(parser: argparse.ArgumentParser, path: tuple[str, ...] = ("sqkf",),
             summary: str | None = None) -> Iterator[tuple[tuple[str, ...], str | None, argparse.ArgumentParser]]:
    """Each runnable command (a leaf of the sub-command tree) with its one-line summary, in the
    order ``sqkf --help`` lists them."""
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        yield path, summary, parser
        return
    for sub in subs:
        helps = {choice.dest: choice.help for choice in sub._choices_actions}
        for name, child in dict((n, c) for n, c in sub.choices.items() if n in helps).items():
            yield from commands(child, (*path, name), helps[name])


def _cell(text: str) -> str:
    """Markdown table cells hold one line and no bare pipe."""
    return " ".join(text.split()).replace("|", "\\|")


def _names(action: argparse.Action) -> str:
    if not action.option_strings:
        return f"`{action.metavar or action.dest}`"
    shown = action.metavar or (action.dest.upper() if action.nargs != 0 else None)
    if action.choices is not None and action.metavar is None and action.nargs != 0:
        shown = "{" + ",".join(map(str, action.choices)) + "}"
    flags = ", ".join(action.option_strings)
    return f"`{flags} {shown}`" if shown else f"`{flags}`"


def _default(action: argparse.Action) -> str:
    if action.required:
        return "required"
    if action.default in (None, [], False, argparse.SUPPRESS) or not action.option_strings:
        return ""
    return f"`{action.default}`"


def _help(action: argparse.Action) -> str:
    text = action.help or ""
    try:
        return text % {"default": action.default, "prog": "", "choices": action.choices}
    except (KeyError, TypeError, ValueError):  # a help with a bare % means itself
        return text


def _section(path: tuple[str, ...], summary: str | None, parser: argparse.ArgumentParser) -> list[str]:
    lines = [f"## `{' '.join(path)}`", ""]
    if summary:
        lines += [summary[0].upper() + summary[1:] + ("" if summary.endswith(".") else "."), ""]
    if parser.description:
        lines += [_cell(parser.description), ""]
    rows = [a for a in parser._actions if a.help is not argparse.SUPPRESS and not isinstance(a, argparse._HelpAction)]
    if rows:
        lines += ["| argument | default | what it is |", "|---|---|---|"]
        lines += [f"| {_names(a)} | {_default(a)} | {_cell(_help(a))} |" for a in rows]
        lines.append("")
    return lines


def reference_markdown(parser: argparse.ArgumentParser | None = None) -> str:
    """The whole page: a contents line, then one section per command."""
    parser = parser or build_parser()
    found = list(commands(parser))
    lines = [HEADER, "Commands: " + ", ".join(f"[`{' '.join(p[1:])}`](#{'-'.join(('sqkf', *p[1:]))})"
                                               for p, _, _ in found) + ".", ""]
    for path, summary, command in found:
        lines += _section(path, summary, command)
    return "\n".join(lines).rstrip("\n") + "\n"


def main(argv: list[str] | None = None) -> int:
    """Write the page to the path given (stdout without one), atomically."""
    argv = sys.argv[1:] if argv is None else argv
    text = reference_markdown()
    if not argv:
        sys.stdout.write(text)
        return 0
    atomic_write_bytes(Path(argv[0]), text.encode("utf-8"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
