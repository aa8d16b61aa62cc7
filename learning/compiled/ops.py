"""The compiled kernels under the names `learning.learners.plain` gives the plain ones: a
learner is built on either (`learning.learners.kernels`)."""

from __future__ import annotations

from kernels.rng import randint, uniform
from learning.compiled.entry_filter import ef_needs_room, ef_step
from learning.compiled.entry_info import ei_needs_room, ei_step
from learning.compiled.kalman import kf_flush, kf_needs_room, kf_run, kf_step
from learning.compiled.noise import noise_parameters
from learning.compiled.selection import (boltzmann_index, glie_probability, greedy_index, iql_select, q_update,
                                         sqkf_select, teamq_select)

__all__ = ["uniform", "randint", "boltzmann_index", "greedy_index", "q_update", "glie_probability", "iql_select",
           "sqkf_select", "teamq_select", "noise_parameters", "ef_needs_room", "ef_step",
           "ei_needs_room", "ei_step", "kf_needs_room", "kf_step", "kf_flush", "kf_run"]
