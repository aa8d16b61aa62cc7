"""Which arithmetic a learner runs, by name: ``compiled`` (numba: the trainer, and learners in
one process with it) or ``plain`` (no compiler: a robot process). The module is imported only
when a learner asks for it, as Gymnasium's registry imports an environment only when it is
made, so a robot that learns plainly never loads numba."""

from __future__ import annotations

import importlib
from types import ModuleType

__all__ = ["KERNELS", "load_kernels"]

KERNELS = {"compiled": "learning.compiled.ops", "plain": "learning.learners.plain"}


def load_kernels(name: str) -> ModuleType:
    """The kernel module ``name`` names; a `ValueError` lists the choices otherwise."""
    if name not in KERNELS:
        raise ValueError(f"kernels: {name!r} is not one of {', '.join(KERNELS)}")
    return importlib.import_module(KERNELS[name])
