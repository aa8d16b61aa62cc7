"""A team's learner state laid out for the compiled round loop, and back.

Per-robot `Learner` objects are the unit the distributed agents run; the trainer packs
their tables side by side so one compiled loop can drive all robots. Team-Q tables and
state-indexed SQKF filters are identical across robots by construction (same shared
seed / same state and global reward), so the team keeps one copy of each and hands every
robot its own copy on export (`learners`); entry-indexed filters differ per robot and
are kept per robot, each in its form: ``efs`` (covariance) or ``eis`` (information), with a
blank one of the other form at its place so that either tuple is indexed by robot.
"""

from __future__ import annotations

import numpy as np

from learning.learners import Learner, LearnerConfig, make_learner, make_team
from learning.learners import team_seeds
from learning.compiled.entry_filter import ef_needs_room
from learning.learners.entry_filter import (EntryFilter, EntryFilterArrays, ef_copy, ef_from_arrays, ef_grown,
                                            ef_to_arrays, new_entry_filter)
from learning.learners.entry_info import (EntryInfoArrays, EntryInfoFilter, ei_copy, ei_from_arrays, ei_grown,
                                          ei_to_arrays, new_entry_info)
from learning.compiled.entry_info import ei_needs_room
from learning.learners.kalman import FilterArrays, RewardFilter, filter_to_arrays, grown, new_filter
from learning.learners.pages import sparse_zeros
from learning.training.kernel import KIND_CODES, LP_FIELDS

__all__ = ["TeamState"]


class TeamState:
    """Flat arrays for `run_round`, built from and exported to per-robot learners."""

    def __init__(self, config: LearnerConfig, seed: int) -> None:
        self.config = config
        self.seed = seed
        self.kind = KIND_CODES[config.kind]
        self.entry = config.kind == "sqkf" and config.kalman and config.kalman_index == "entry"
        self.lp = np.array([config.learning_rate, config.discount, config.tau, config.random_action_probability,
                            config.c_r, config.p_threshold, config.sqkf_tau_decay, config.sqkf_tau_min,
                            1.0 if config.kalman else 0.0, 1.0 if self.entry else 0.0,
                            1.0 if config.arbitrate else 0.0], dtype=np.float64)
        assert len(self.lp) == len(LP_FIELDS)
        self.pack(self._fresh(), fresh=True)

    def _fresh(self) -> list[Learner]:
        """Untrained learners; for team Q only robot 0's copy, the others being identical."""
        if self.config.kind == "team":
            return [make_learner(self.config, 0, team_seeds(self.config, self.seed)[0])]
        return make_team(self.config, self.seed)

    def pack(self, learners: list[Learner], fresh: bool = False) -> None:
        """Take the state of ``learners`` (one per robot, in sequence order). ``fresh``: untrained
        learners made for this team and used no more, so their filters are taken as they are and
        their tables, zeros, made as zeros: neither takes memory until a state is visited."""
        cfg = self.config
        take = (lambda f: f) if fresh else _copy
        first = learners[0]
        if cfg.kind == "team":
            self.tables = sparse_zeros(first.table.shape, first.table.dtype) if fresh else first.table.copy()
            self.offsets = np.array([0, self.tables.shape[1]], dtype=np.int64)
            self.visits = first.visits.copy()
            self.rngs = first.rng_state[None, :].copy()
        else:
            widths = [lr.table.shape[1] for lr in learners]
            self.offsets = np.concatenate([[0], np.cumsum(widths)]).astype(np.int64)
            self.tables = (sparse_zeros((first.table.shape[0], int(self.offsets[-1])), first.table.dtype) if fresh
                           else np.ascontiguousarray(np.concatenate([lr.table for lr in learners], axis=1)))
            self.visits = np.zeros(1, dtype=np.int64)
            self.rngs = np.stack([lr.rng_state for lr in learners]).copy()
        self.taus = np.array([float(lr.tau[0]) if hasattr(lr, "tau") else 0.0 for lr in learners])
        kf = getattr(first, "filter", None)
        self.kf = take(kf.f) if isinstance(kf, RewardFilter) else new_filter(1, 1, 0.0, 0.1, 2, 1e-9)
        # the compiled loop takes a filter of each form per robot; the blank ones are never used
        filters = [lr.filter if self.entry else None for lr in learners]
        self.forms = np.array([isinstance(f, EntryInfoFilter) for f in filters], dtype=np.int64)
        self.efs = tuple(take(f.f) if isinstance(f, EntryFilter) else _blank_covariance(cfg.kalman_dtype)
                         for f in filters)
        self.eis = tuple(take(f.f) if isinstance(f, EntryInfoFilter) else _blank_information(cfg.kalman_dtype)
                         for f in filters)

    def reset(self) -> None:
        """Back to untrained robots (zero tables, fresh schedules), same seeds."""
        self.pack(self._fresh(), fresh=True)

    def grow_filter(self) -> None:
        """Room for the next step: the team's filter, or each robot's entry filter that needs it."""
        if self.entry:
            self.efs = tuple(ef_grown(f) if ef_needs_room(f) else f for f in self.efs)
            self.eis = tuple(ei_grown(f) if ei_needs_room(f) else f for f in self.eis)
        else:
            self.kf = grown(self.kf)

    def learners(self) -> list[Learner]:
        """Each robot's learner with its own copy of the state (what a robot process loads)."""
        team = make_team(self.config, self.seed)
        for i, lr in enumerate(team):
            lr.load_arrays(self.robot_arrays(i))
        return team

    def robot_arrays(self, i: int) -> dict[str, np.ndarray]:
        """Robot ``i``'s arrays in the layout its `Learner.load_arrays` expects."""
        cfg = self.config
        out: dict[str, np.ndarray] = {}
        if cfg.kind == "team":  # identical for every robot: hand out the one copy, read-only
            for name, arr in (("q", self.tables), ("visits", self.visits), ("rng_state", self.rngs[0])):
                view = arr.view()
                view.flags.writeable = False
                out[name] = view
            return out
        out["q"] = self.tables[:, self.offsets[i]:self.offsets[i + 1]].copy()
        out["rng_state"] = self.rngs[i].copy()
        if cfg.kind == "sqkf":
            out["tau"] = self.taus[i:i + 1].copy()
            if self.entry:
                arrays = ei_to_arrays(self.eis[i]) if self.forms[i] else ef_to_arrays(self.efs[i])
                out.update({f"kf_{k}": v for k, v in arrays.items()})
            elif cfg.kalman:
                out.update({f"kf_{k}": v for k, v in filter_to_arrays(self.kf).items()})
        return out

    def snapshot(self) -> dict[str, object]:
        return {"tables": self.tables.copy(), "visits": self.visits.copy(), "rngs": self.rngs.copy(),
                "taus": self.taus.copy(), "kf": _copy(self.kf), "efs": tuple(_copy(f) for f in self.efs),
                "eis": tuple(_copy(f) for f in self.eis)}

    def checkpoint_arrays(self) -> dict[str, np.ndarray]:
        snap = self.snapshot()
        out = {"tables": snap["tables"], "visits": snap["visits"], "rngs": snap["rngs"], "taus": snap["taus"],
               **{f"kf_{n}": a for n, a in zip(FilterArrays._fields, snap["kf"])}}
        for i, f in enumerate(snap["efs"]):
            out.update({f"ef{i}_{k}": v for k, v in ef_to_arrays(f).items()})
        for i, f in enumerate(snap["eis"]):
            out.update({f"ei{i}_{k}": v for k, v in ei_to_arrays(f).items()})
        out["filter_forms"] = self.forms.copy()
        return out

    def restore_checkpoint(self, data: dict[str, np.ndarray]) -> None:
        saved_forms = data.get("filter_forms", np.zeros_like(self.forms))  # before the information form: all covariance
        if not np.array_equal(saved_forms, self.forms):
            raise ValueError(f"filter_forms: the checkpoint holds the robots' entry filters as {_forms(saved_forms)}, "
                             f"this team as {_forms(self.forms)} (set kalman_storage to resume it)")
        efs = tuple(ef_from_arrays({k: data[f"ef{i}_{k}"] for k in EntryFilterArrays._fields}, like)
                    for i, like in enumerate(self.efs))
        eis = tuple(ei_from_arrays({k: data[f"ei{i}_{k}"] for k in EntryInfoArrays._fields if f"ei{i}_{k}" in data},
                                   like) if self.forms[i] else like for i, like in enumerate(self.eis))
        self.restore({"tables": data["tables"], "visits": data["visits"], "rngs": data["rngs"], "taus": data["taus"],
                      "kf": FilterArrays(*(data[f"kf_{n}"] for n in FilterArrays._fields)), "efs": efs, "eis": eis})

    def restore(self, snap: dict[str, object]) -> None:
        # only the states whose values differ are written: the tables are zeros the system hands over
        # page by page, and a fresh team resumed from a checkpoint would otherwise hold every page of them
        changed = np.flatnonzero((self.tables != snap["tables"]).any(axis=1))
        self.tables[changed] = np.asarray(snap["tables"])[changed]
        self.visits = snap["visits"].copy()
        self.rngs = snap["rngs"].copy()
        self.taus = snap["taus"].copy()
        self.kf = _copy(snap["kf"])
        self.efs = tuple(_copy(f) for f in snap["efs"])
        self.eis = tuple(_copy(f) for f in snap["eis"])


def _copy(f: FilterArrays | EntryFilterArrays | EntryInfoArrays) -> FilterArrays | EntryFilterArrays | EntryInfoArrays:
    if isinstance(f, EntryInfoArrays):
        return ei_copy(f)  # its blank rows stay unwritten
    if isinstance(f, EntryFilterArrays):
        return ef_copy(f)  # nor its pool's reservation
    return type(f)(*(a.copy() for a in f))


def _forms(forms: np.ndarray) -> str:
    return ", ".join("information" if f else "covariance" for f in forms)


def _blank_covariance(dtype: str) -> EntryFilterArrays:
    """A stand-in of the robots' type (a tuple the compiled loop indexes holds one type)."""
    return new_entry_filter(1, 1, 0.0, 0.1, 2, 1e-9, pool=1, dtype=dtype)


def _blank_information(dtype: str) -> EntryInfoArrays:
    return new_entry_info(1, 1, 0.0, 0.1, 2, 1e-9, rows=1, chunks=2, dtype=dtype)
