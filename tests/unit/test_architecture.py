"""Who may import whom: the import-linter contracts in pyproject.toml, run by the real tool.

The thesis's distributed design (§6.3, Fig 6.3) has the env server and each robot as separate
programs that share only the interfaces between them; docs/architecture.md §2 turns that into
layers and rules. Each rule is a contract, and each contract is shown to catch a violation
planted in a copy of the tree.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from repo_paths import REPO

ROOT = REPO
LINT = Path(sys.executable).with_name("lint-imports")
CONFIG = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]

# contract id → (file of the copy, the import added at its end): one violation of that contract alone
PLANTED = {
    "layers": ("world/config.py", "import learning.learners.config"),
    "services": ("observer/traffic.py", "import env_service.service"),
    "contract": ("protocol/keys.py", "import numba"),
    "robot-model": ("robot_model/control/kinematics.py", "import scipy"),
    "offline": ("world/reward.py", "import zenoh"),
    "acyclic": ("transport/trace.py", "import transport.rpc"),
    "no-compiler-in-robots": ("robot_agent/inbox.py", "import learning.compiled.ops"),
    "ray-optional": ("learning/training/runner.py", "import ray"),
}


def _lint(root: Path, contract: str | None = None) -> subprocess.CompletedProcess[str]:
    which = ["--contract", contract] if contract else []
    return subprocess.run([str(LINT), "--no-cache", "--no-logo", *which, "--config", str(root / "pyproject.toml")],
                          cwd=root, env={"PYTHONPATH": str(root), "PATH": "/usr/bin:/bin"}, capture_output=True,
                          text=True, timeout=120)


def test_every_import_contract_is_kept() -> None:
    """§6.3 / docs/architecture.md §2: the layers hold, the services are peers, the contract and the
    robot model load no compiler or network, a robot loads no compiler, and no package's modules
    import each other in a loop."""
    done = _lint(ROOT)
    assert done.returncode == 0, done.stdout + done.stderr
    assert f"{len(CONFIG['contracts'])} kept, 0 broken" in done.stdout


def test_every_contract_has_a_planted_violation() -> None:
    """Each rule of docs/architecture.md §2 is shown to fail when broken (below), none is left untried."""
    assert set(PLANTED) == {c["id"] for c in CONFIG["contracts"]}


@pytest.mark.parametrize("contract", sorted(PLANTED))
def test_a_planted_violation_breaks_its_contract(contract: str, tmp_path: Path) -> None:
    """A copy of the tree with one import that docs/architecture.md §2 forbids fails that contract."""
    tree = tmp_path / "tree"
    for package in CONFIG["root_packages"]:
        shutil.copytree(ROOT / package, tree / package, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", tree / "pyproject.toml")
    assert _lint(tree, contract).returncode == 0  # the copy keeps it until the import is planted
    where, line = PLANTED[contract]
    planted = tree / where
    planted.write_text(f"{planted.read_text()}\n{line}\n")
    done = _lint(tree, contract)
    assert done.returncode != 0, done.stdout
    assert "BROKEN" in done.stdout
