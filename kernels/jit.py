"""Compile a plain module's functions with numba, as one set: each function's calls to the
others of the set are calls to their compiled forms. A kernel then has one source, which a
process with no compiler runs as plain Python (a robot) and the trainer runs compiled."""

from __future__ import annotations

import types
from typing import Callable

from numba import njit

__all__ = ["compile_together"]


def compile_together(module: types.ModuleType, *names: str,
                     using: dict[str, Callable[..., object]] | None = None) -> tuple[Callable[..., object], ...]:
    """The compiled forms of ``module``'s functions ``names`` (cached on disk beside the module).
    ``using`` binds other names their calls reach to compiled functions written apart (a kernel
    whose plain form is vectorised differently)."""
    space = {**vars(module), **(using or {})}  # the module's globals, the set's names bound to the compiled forms
    compiled = []
    for name in names:
        plain = getattr(module, name)
        twin = types.FunctionType(plain.__code__, space, name, plain.__defaults__, plain.__closure__)
        twin.__qualname__, twin.__module__ = plain.__qualname__, plain.__module__
        space[name] = fn = njit(cache=True)(twin)
        compiled.append(fn)
    return tuple(compiled)
