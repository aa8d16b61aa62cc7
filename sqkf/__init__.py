"""The composition root: the ``sqkf`` command, which gathers every package's sub-commands, and
the local harness, which runs the env, the robots and the observers on one machine (as
processes, `sqkf.harness`; or as threads of one process, `sqkf.inprocess`). Nothing below
imports it."""
