"""numba loads without its BLAS probe in every process `sqkf` starts (kernels/loading.py): the
world's kernels run (the env's step, §3.2's box dynamics) and scipy.linalg stays unloaded until
someone asks for it; and its cache is the one of the kernels' sources as they are, so a kernel
never comes back from it with an older version of another it calls."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from kernels.loading import kernel_cache_dir

_REPO = Path(__file__).resolve().parents[2]

_STEP = ("from world.config import WorldConfig\nfrom world.kinematic import World\n"
         "world = World(WorldConfig(), seed=3)\nworld.reset()\nworld.step((0, 1, 2))\n")


def _probe(code: str) -> str:
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    return done.stdout.strip()


def test_the_worlds_kernels_run_without_loading_scipy_linalg():
    """An env's step through numba's cached kernels, and scipy.linalg is not imported; importing
    it afterwards works as ever."""
    out = _probe("import sys\nfrom kernels.loading import install_numba_hooks\ninstall_numba_hooks()\n" + _STEP +
                 "print('numba.np.arraymath' in sys.modules, 'scipy.linalg' in sys.modules)\nimport scipy.linalg\nprint(scipy.linalg.cython_blas.__name__)\n")
    assert out.splitlines() == ["True False", "scipy.linalg.cython_blas"]  # the kernels loaded, scipy.linalg not


def test_with_scipy_linalg_already_loaded_numba_keeps_its_blas():
    """The hook holds back nothing that is already there: numba then finds BLAS as it always did."""
    out = _probe("import scipy.linalg\nfrom kernels.loading import install_numba_hooks\ninstall_numba_hooks()\n" + _STEP +
                 "import numba.np.arraymath as a\nprint(a._HAVE_BLAS)\n")
    assert out == "True"


def test_numba_caches_in_the_directory_of_these_kernels_sources():
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    done = subprocess.run([sys.executable, "-c", "from kernels.loading import install_numba_hooks\n"
                           "install_numba_hooks()\nimport numba\nprint(numba.config.CACHE_DIR)"],
                          capture_output=True, text=True, timeout=120, check=True, env=env, cwd=_REPO)
    assert done.stdout.strip() == str(kernel_cache_dir())


def test_a_change_to_a_kernels_source_and_only_that_gives_another_cache(tmp_path):
    """The plain filter steps (compiled into the trainer's loop) change the directory; a module
    with no kernel in it does not."""
    for package in ("kernels", "learning", "world"):
        shutil.copytree(_REPO / package, tmp_path / package, ignore=shutil.ignore_patterns("__pycache__"))
    first = kernel_cache_dir(tmp_path)
    options = tmp_path / "learning" / "options.py"
    options.write_text(options.read_text() + "\n# a comment\n")
    assert kernel_cache_dir(tmp_path) == first
    plain = tmp_path / "learning" / "learners" / "plain.py"
    plain.write_text(plain.read_text() + "\n# a comment\n")
    assert kernel_cache_dir(tmp_path) != first


@pytest.mark.parametrize("source", ["learning/planning/arbitration.py", "learning/learners/entry_filter_arrays.py",
                                    "learning/learners/joint.py"])
def test_a_change_to_a_module_a_kernel_takes_source_or_constants_from_gives_another_cache(tmp_path, source):
    """Modules that compile nothing themselves but that a kernel is compiled from: §2.5's switch
    and the joint-action codes (compiled as they stand in another file), the entry filter's field
    indices (taken in as constants). A kernel cached before such a change would run the old code."""
    for package in ("kernels", "learning", "world"):
        shutil.copytree(_REPO / package, tmp_path / package, ignore=shutil.ignore_patterns("__pycache__"))
    first = kernel_cache_dir(tmp_path)
    changed = tmp_path / source
    changed.write_text(changed.read_text() + "\n# a comment\n")
    assert kernel_cache_dir(tmp_path) != first
