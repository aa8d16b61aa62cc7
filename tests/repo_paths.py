"""Where the tests find the repository's own files, wherever a test module sits under tests/."""

from __future__ import annotations

from pathlib import Path

TESTS = Path(__file__).resolve().parent
REPO = TESTS.parent
PROCS = TESTS / "procs"  # helper programs the process tests start
DEPLOY = REPO / "deploy"
