"""The ``sqkf`` console script and ``python -m sqkf``. The stop signals are taken first, before
the imports, so that a process stopped at any moment says so in one line (`transport.signals`)."""

from __future__ import annotations

import sys

from transport.signals import Interrupted, exit_code, interrupt_on_signals, stopped_line

__all__ = ["launch"]


def launch() -> None:
    interrupt_on_signals()
    try:
        from sqkf.cli import main

        code = main()
    except Interrupted as stop:  # before a command began: the imports, the parser
        print(stopped_line("sqkf", stop.signum), file=sys.stderr, flush=True)
        code = exit_code(stop.signum)
    sys.exit(code)
