"""The ``sqkf`` console script and ``python -m sqkf``. The stop signals are taken first, before
the imports, so that a process stopped at any moment says so in one line (`transport.signals`).

pydantic looks for plugins among every installed distribution's entry points when it builds its
first model: some 20 ms of every process's start, for plugins our wire models never use. So sqkf
turns that search off (``PYDANTIC_DISABLE_PLUGINS``) unless the user's environment sets it."""

from __future__ import annotations

import os
import sys
from typing import MutableMapping

from kernels.loading import install_numba_hooks
from transport.signals import exit_code, interrupt_on_signals, is_stop, received, settle, stopped_line

__all__ = ["launch", "without_pydantic_plugins"]


def without_pydantic_plugins(environ: MutableMapping[str, str]) -> None:
    """No plugin search in this process and the ones it starts, unless ``environ`` says otherwise."""
    environ.setdefault("PYDANTIC_DISABLE_PLUGINS", "__all__")


def launch() -> None:
    interrupt_on_signals()
    without_pydantic_plugins(os.environ)
    install_numba_hooks()
    try:
        from sqkf.cli import main

        code = main()
    except BaseException as exc:  # stopped before a command began: the imports, the parser
        signum = received()
        if signum is None or not is_stop(exc):
            raise
        settle()
        print(stopped_line("sqkf", signum), file=sys.stderr, flush=True)
        code = exit_code(signum)
    sys.exit(code)
