"""The learners' arithmetic compiled with numba: what the fast trainer's round loop and the
per-robot `Learner` classes in one process run. `learning.learners.plain` is the same
arithmetic without a compiler, for robot processes; `ops` gives both the same names."""
