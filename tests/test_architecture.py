"""Who may import whom: the import-linter contracts in pyproject.toml, run by the real tool.

The thesis's distributed design (§6.3, Fig 6.3) has the env server and each robot as separate
programs that share only the interfaces between them; DESIGN §2 turns that into import rules.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
LINT = Path(sys.executable).with_name("lint-imports")


def _lint(contract: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(LINT), "--no-cache", "--no-logo", "--contract", contract, str(ROOT / "pyproject.toml")],
                          cwd=ROOT, capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("contract", ["layers", "acyclic"])
def test_import_contract_is_kept(contract: str) -> None:
    """§6.3: the env and vision services import only the contract (`protocol`), the robot agent
    stands above them, `protocol` imports none of them, and no package's modules import each
    other in a loop."""
    done = _lint(contract)
    assert done.returncode == 0, f"contract {contract!r} broken:\n{done.stdout}{done.stderr}"
    assert "KEPT" in done.stdout
