"""``python -m sqkf``: the ``sqkf`` command."""

import sys

from sqkf.cli import main

sys.exit(main())
