"""How the compiled maths load in our processes: numba without its BLAS probe, from a cache kept
per version of the kernels' sources, and BLAS (numpy's) on one thread (`BLAS_THREADS`, which
`sqkf.threads` sets before numpy loads and a Ray job's runtime environment sets on its worker).

numba keys a cached kernel by its own source file only: a kernel that calls one from another file
(the trainer's round loop calls the filters' steps, compiled into it) would come back from the
cache with the old callee after that file changed, and run it. So when numba is first imported,
unless ``NUMBA_CACHE_DIR`` is set already, it is pointed at a directory named by a digest of every
source a kernel is compiled from (`kernel_sources`): change one, and every kernel compiles afresh.
Those are the files that compile a kernel and every project module they import, followed through
the modules imported in turn: a plain source compiled as it stands (`kernels.jit.compile_together`)
and the constants a kernel takes in when it compiles (the field indices of a filter's arrays) live
in modules that compile nothing themselves.

When numba's array maths first load (at a process's first kernel call), numba checks that a BLAS
is there for ``np.dot`` and the like by importing ``scipy.linalg``: a third of a second of CPU at
every env's, experiment's and trainer's start. No kernel of ours calls BLAS (they are loops over
scalars), so `install_numba_hooks` lets that one import fail while numba's array maths load, and
numba records that it has no BLAS. A kernel that did call ``np.dot`` would then fail to compile,
with numba's "unsupported NumPy function" error, in these processes only. scipy itself still
imports as usual, before and after. The hook costs nothing in a process that never loads numba
(a robot)."""

from __future__ import annotations

import hashlib
import importlib.abc
import importlib.machinery
import os
import re
import sys
import types
from pathlib import Path
from typing import Sequence

__all__ = ["install_numba_hooks", "BLAS_THREADS", "kernel_sources", "kernel_cache_dir", "sources_digest"]

_ROOT = Path(__file__).resolve().parent.parent
_PACKAGES = ("kernels", "learning", "world")
_COMPILED_FROM = ("learning/learners/plain.py",)  # compiled as it stands by `kernels.jit.compile_together`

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


# ``from a.b import (c, d)`` or ``import a.b``, at any indent (a lazy import counts as well)
_IMPORT = re.compile(r"^[ \t]*(?:from[ \t]+([\w.]+)[ \t]+import[ \t]+(\([^)]*\)|[^\n#]*)|import[ \t]+([\w., \t]+))",
                     re.MULTILINE)


def _module_file(name: str, root: Path) -> Path | None:
    """The project file of module ``name`` (its package's ``__init__.py``), None if it is not ours."""
    as_path = root / name.replace(".", "/")
    for path in (as_path.with_suffix(".py"), as_path / "__init__.py"):
        if path.is_file():
            return path
    return None


def _imported(path: Path, root: Path) -> set[Path]:
    """The project modules ``path`` imports (``from a import b`` names module a, and a.b if a is a
    package and b one of its modules)."""
    found = set()
    for source, names, modules in _IMPORT.findall(path.read_text(encoding="utf-8")):
        if modules:
            candidates = [m.split()[0] for m in modules.split(",") if m.split()]
        else:
            package = _module_file(source, root)
            if package is None:
                continue
            found.add(package)
            if package.name != "__init__.py":
                continue
            candidates = [f"{source}.{n.split()[0]}" for n in names.strip("()").split(",") if n.split()]
        found.update(f for f in (_module_file(c, root) for c in candidates) if f is not None)
    return found


def kernel_sources(root: Path = _ROOT) -> list[Path]:
    """The files kernels are compiled from: those that compile one, and the project modules they
    import, followed to the end."""
    found = {root / name for name in _COMPILED_FROM}
    for package in _PACKAGES:
        for path in (root / package).rglob("*.py"):
            text = path.read_text(encoding="utf-8")
            if "njit" in text or "compile_together" in text:
                found.add(path)
    todo = list(found)
    while todo:
        for path in _imported(todo.pop(), root) - found:
            found.add(path)
            todo.append(path)
    return sorted(found)


def sources_digest(paths: Sequence[Path], root: Path = _ROOT) -> str:
    """16 hex digits that change with any of ``paths``' names (under ``root``) or contents."""
    digest = hashlib.sha256()
    for path in paths:
        digest.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()[:16]


def kernel_cache_dir(root: Path = _ROOT) -> Path:
    """Where numba caches this version of the kernels (under ``$XDG_CACHE_HOME``, or ``~/.cache``)."""
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "sqkf" / "numba" / sources_digest(kernel_sources(root), root)


class _CacheFinder(importlib.abc.MetaPathFinder):
    """Points numba's cache at `kernel_cache_dir` as numba is imported (it reads the setting then)."""

    def find_spec(self, name: str, path: Sequence[str] | None, target: types.ModuleType | None = None
                  ) -> importlib.machinery.ModuleSpec | None:
        if name == "numba" and "NUMBA_CACHE_DIR" not in os.environ:
            os.environ["NUMBA_CACHE_DIR"] = str(kernel_cache_dir())
        return None


def install_numba_hooks() -> None:
    """Install the hooks (once): numba's array maths, when they load, find no BLAS, and numba's
    cache is the one of these kernels' sources. Either costs nothing where numba never loads."""
    if not any(isinstance(f, _Finder) for f in sys.meta_path):
        sys.meta_path.insert(0, _Finder())
    if "numba" not in sys.modules and not any(isinstance(f, _CacheFinder) for f in sys.meta_path):
        sys.meta_path.insert(0, _CacheFinder())
