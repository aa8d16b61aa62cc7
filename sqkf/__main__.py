"""``python -m sqkf``: the ``sqkf`` command."""

from sqkf.launch import launch

launch()
