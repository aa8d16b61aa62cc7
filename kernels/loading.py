"""How the compiled maths load in our processes: numba without its BLAS probe, and BLAS (numpy's)
on one thread (`BLAS_THREADS`, which `sqkf.threads` sets before numpy loads and a Ray job's
runtime environment sets on its worker).

When numba's array maths first load (at a process's first kernel call), numba checks that a BLAS
is there for ``np.dot`` and the like by importing ``scipy.linalg``: a third of a second of CPU at
every env's, experiment's and trainer's start. No kernel of ours calls BLAS (they are loops over
scalars), so `skip_blas_probe` lets that one import fail while numba's array maths load, and
numba records that it has no BLAS. A kernel that did call ``np.dot`` would then fail to compile,
with numba's "unsupported NumPy function" error, in these processes only. scipy itself still
imports as usual, before and after. The hook costs nothing in a process that never loads numba
(a robot)."""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import sys
import types
from typing import Sequence

__all__ = ["skip_blas_probe", "BLAS_THREADS"]

# the reward filter's products are small and a trainer runs one worker per core: BLAS threads only contend
BLAS_THREADS = {var: "1" for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")}

_ARRAY_MATHS = "numba.np.arraymath"
_PROBE = "scipy.linalg.cython_blas"


class _Loader(importlib.abc.Loader):
    def __init__(self, inner: importlib.abc.Loader) -> None:
        self.inner = inner

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> types.ModuleType | None:
        return self.inner.create_module(spec)

    def exec_module(self, module: types.ModuleType) -> None:
        held = _PROBE not in sys.modules  # loaded already, scipy.linalg makes the probe free
        if held:
            sys.modules[_PROBE] = None  # type: ignore[assignment]  # `import` of it raises ImportError
        try:
            self.inner.exec_module(module)
        finally:
            if held and sys.modules.get(_PROBE, 0) is None:
                del sys.modules[_PROBE]


class _Finder(importlib.abc.MetaPathFinder):
    def find_spec(self, name: str, path: Sequence[str] | None, target: types.ModuleType | None = None
                  ) -> importlib.machinery.ModuleSpec | None:
        if name != _ARRAY_MATHS:
            return None
        for finder in sys.meta_path:
            if finder is self or not hasattr(finder, "find_spec"):
                continue
            spec = finder.find_spec(name, path, target)
            if spec is not None and spec.loader is not None:
                spec.loader = _Loader(spec.loader)
                return spec
        return None


def skip_blas_probe() -> None:
    """Install the hook (once): numba's array maths, when they load, find no BLAS."""
    if not any(isinstance(f, _Finder) for f in sys.meta_path):
        sys.meta_path.insert(0, _Finder())
