"""``sqkf train|evaluate|demo|experiment``: the learning package's sub-commands."""
