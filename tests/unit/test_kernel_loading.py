"""numba loads without its BLAS probe in every process `sqkf` starts (kernels/loading.py): the
world's kernels run (the env's step, §3.2's box dynamics) and scipy.linalg stays unloaded until
someone asks for it."""

from __future__ import annotations

import subprocess
import sys

_STEP = ("from world.config import WorldConfig\nfrom world.kinematic import World\n"
         "world = World(WorldConfig(), seed=3)\nworld.reset()\nworld.step((0, 1, 2))\n")


def _probe(code: str) -> str:
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    return done.stdout.strip()


def test_the_worlds_kernels_run_without_loading_scipy_linalg():
    """An env's step through numba's cached kernels, and scipy.linalg is not imported; importing
    it afterwards works as ever."""
    out = _probe("import sys\nfrom kernels.loading import skip_blas_probe\nskip_blas_probe()\n" + _STEP +
                 "print('numba.np.arraymath' in sys.modules, 'scipy.linalg' in sys.modules)\nimport scipy.linalg\nprint(scipy.linalg.cython_blas.__name__)\n")
    assert out.splitlines() == ["True False", "scipy.linalg.cython_blas"]  # the kernels loaded, scipy.linalg not


def test_with_scipy_linalg_already_loaded_numba_keeps_its_blas():
    """The hook holds back nothing that is already there: numba then finds BLAS as it always did."""
    out = _probe("import scipy.linalg\nfrom kernels.loading import skip_blas_probe\nskip_blas_probe()\n" + _STEP +
                 "import numba.np.arraymath as a\nprint(a._HAVE_BLAS)\n")
    assert out == "True"
