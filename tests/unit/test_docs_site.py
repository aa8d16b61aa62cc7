"""The documentation site (issue #30 item 2) builds with MkDocs in strict mode: a broken link, a
missing anchor or a page of docs/ left out of the navigation fails the build, so it fails here."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from repo_paths import REPO

ROOT = REPO


def _build(config: Path, out: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-f", str(config), "-d", str(out)],
                          capture_output=True, text=True, timeout=120, cwd=ROOT,
                          env={**os.environ, "NO_MKDOCS_2_WARNING": "1"})


def test_the_site_builds_strictly_with_every_page_of_docs(tmp_path):
    done = _build(ROOT / "mkdocs.yml", tmp_path / "site")
    assert done.returncode == 0, done.stderr
    pages = sorted(p.relative_to(ROOT / "docs").with_suffix("").as_posix() for p in (ROOT / "docs").rglob("*.md"))
    for page in pages:
        built = tmp_path / "site" / ("index.html" if page == "index" else f"{page}/index.html")
        assert built.is_file(), page


def test_a_broken_link_fails_the_build(tmp_path):
    """The check the site relies on, shown to bite: the same site with one link to no page."""
    docs = tmp_path / "docs"
    docs.mkdir()
    for page in (ROOT / "docs").glob("*.md"):
        (docs / page.name).write_text(page.read_text())
    (docs / "index.md").write_text((docs / "index.md").read_text() + "\n[gone](no-such-page.md)\n")
    config = tmp_path / "mkdocs.yml"
    config.write_text((ROOT / "mkdocs.yml").read_text().replace("docs_dir: docs", f"docs_dir: {docs}"))
    done = _build(config, tmp_path / "site")
    assert done.returncode != 0 and "no-such-page.md" in done.stderr


def test_the_command_line_reference_matches_the_parsers():
    """docs/cli.md is the parsers' own account of every command (issue #30 item 2): a changed
    option, default or help fails here until `python -m sqkf.cli_reference docs/cli.md` rewrites it."""
    from sqkf.cli_reference import reference_markdown

    page = (ROOT / "docs" / "cli.md").read_text(encoding="utf-8")
    assert page == reference_markdown(), "docs/cli.md is stale: run python -m sqkf.cli_reference docs/cli.md"


def test_the_command_line_reference_names_every_option_of_every_command():
    """The generated page leaves nothing out: each leaf command's every option string appears in
    its own section (read from argparse, not from the page's generator)."""
    import argparse

    from sqkf.cli import build_parser

    page = (ROOT / "docs" / "cli.md").read_text(encoding="utf-8")
    sections = {s.split("`", 1)[0]: s for s in page.split("\n## `sqkf ")[1:]}

    def leaves(parser: argparse.ArgumentParser, path: str):
        subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        if not subs:
            yield path, parser
        for sub in subs:
            for name, child in sub.choices.items():
                yield from leaves(child, f"{path} {name}".strip())

    found = dict(leaves(build_parser(), ""))
    assert set(found) == set(sections)
    for name, parser in found.items():
        for action in parser._actions:
            for flag in action.option_strings:
                if flag not in ("-h", "--help"):
                    assert flag in sections[name], (name, flag)
