"""The ``sqkf`` console script and ``python -m sqkf``. The stop signals are taken first, before
the imports, so that a process stopped at any moment says so in one line (`transport.signals`)."""

from __future__ import annotations

import sys

from kernels.loading import install_numba_hooks
from transport.signals import exit_code, interrupt_on_signals, is_stop, received, settle, stopped_line

__all__ = ["launch"]


def launch() -> None:
    interrupt_on_signals()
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
