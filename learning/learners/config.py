"""Learner parameters (thesis §3.4.4, §3.5.2, §4.2), validated so a bad value fails at
once with its field name."""

from __future__ import annotations

from typing import Any, Literal, Mapping, Self, get_args

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from protocol.actions import N_ACTIONS
from protocol.config_files import validation_message

__all__ = ["LearnerConfig", "LearnerKind", "LEARNER_KINDS", "KIND_DEFAULTS", "checked_config"]

LearnerKind = Literal["independent", "team", "sqkf", "hysteretic", "lenient", "distributed", "vdn", "iqkf"]
LEARNER_KINDS: tuple[str, ...] = get_args(LearnerKind)  # the one list of kinds

# Chapter 4 gives SQKF no learning rate or discount: these are the values chosen by
# experiment (docs/architecture.md §8); the other learners keep §3.4.4's.
KIND_DEFAULTS: dict[str, dict[str, Any]] = {"sqkf": {"learning_rate": 0.1, "discount": 0.9}}
INFORMATION_WIDTH = 120  # entries per state above which kalman_storage="auto" takes the information form


class LearnerConfig(BaseModel):
    """One set of parameters for all three learners; each uses the fields it needs."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    kind: LearnerKind = "sqkf"
    n_robots: int = Field(3, ge=1, le=20)
    n_states: int = Field(8192, ge=1)
    n_actions: int = Field(N_ACTIONS, ge=1)
    learning_rate: float = Field(0.8, gt=0, le=1, description="η of eq 3.7 / ε of eq 4.2")
    discount: float = Field(0.9, ge=0, lt=1, description="β of eq 3.7 / μ of eq 4.2")
    tau: float = Field(0.9, gt=0, description="Boltzmann temperature of eq 3.6 (independent Q)")
    random_action_probability: float = Field(0.2, ge=0, le=1, description="§3.4.3.5 (independent Q)")
    c_r: float = Field(0.9, gt=0, lt=1, description="eq 3.19 (team Q)")
    p_threshold: float = Field(0.1, ge=0, le=1, description="eq 3.19 lower bound (team Q)")
    sqkf_tau0: float = Field(1.0, gt=0, description="τ of eq 4.1 at the start (printed without τ: P ∝ e^Q, τ = 1)")
    sqkf_tau_decay: float = Field(1.0, gt=0, le=1, description="τ ← τ·decay every step (§4.2.1 prints 0.999)")
    sqkf_tau_min: float = Field(1e-6, gt=0, description="floor on τ so eq 4.1 stays defined")
    sqkf_tau_per_round: bool = Field(True, description="restart τ at τ0 when a round starts (§4.2.1 read per round)")
    kalman: bool = Field(True, description="SQKF: learn from the Kalman-filtered reward (§4.2.2)")
    kalman_index: Literal["entry", "state"] = Field(
        "entry", description="what C_t of §4.2.2.2 indexes: the robot's own Q entry (s, a¹..aⁱ), or the world state")
    kalman_var0: float = Field(0.1, gt=0, description="initial σ² (§4.2.2.2)")
    kalman_mu0: float = Field(0.0, description="initial μ (§4.2.2.3)")
    kalman_window: int = Field(201, ge=2, description="n > 200 steps of b̂ history (§4.2.2.3)")
    kalman_min_var: float = Field(1e-2, gt=0, description="floor on the re-estimated σ² (§4.2.2.3)")
    kalman_across_states: Literal["cut", "carry"] = Field(
        "cut", description="entry filter, at a change of world state: b is unknown afterwards (cut: each state's "
                             "estimates compare its own pushes) or keeps its mean and variance (carry)")
    kalman_change_var: float = Field(0.0, ge=0, description="entry filter, carry: variance added to b when the "
                                                            "world state changes")
    kalman_dtype: Literal["float64", "float32"] = Field(
        "float64", description="entry filter: what its covariance blocks are held as (float32: half the memory, "
                               "estimates to float32's precision; five robots)")
    kalman_storage: Literal["auto", "covariance", "information"] = Field(
        "auto", description="entry filter, cut: hold each state's posterior as its covariance (dense over the "
                            "entries tried) or in information form (its precision's edges, solved for r̂ after "
                            "each step; memory grows with the pushes observed); auto: information form for a "
                            f"robot with more than {INFORMATION_WIDTH} entries per state")
    arbitrate: bool = Field(False, description="§2.5: when the box is trapped (a local minimum), the leader's "
                                               "planner decides until it has escaped (sequential learners)")
    plan_eps: float = Field(2.0, gt=0, description="§2.5, arbitrate: ε_m of the local-minimum detector, world "
                                                    "units (the thesis: 'a small positive ε_m')")
    plan_window: int = Field(3, ge=3, description="§2.5, arbitrate: the detector's n ≥ 3 successive positions")
    plan_release: Literal["nearer", "away"] = Field(
        "nearer", description="§2.5, arbitrate: when the robots are away from the local minimum and the learners "
                              "decide again: the box nearer the goal than where it was trapped by plan_margin "
                              "(nearer), or plan_margin from that place in any direction (away)")
    plan_margin: float = Field(20.0, ge=0, description="§2.5, arbitrate: the distance of plan_release, world units")
    plan_max_steps: int = Field(400, ge=1, description="§2.5, arbitrate: the most steps the planner decides for "
                                                       "at one trap")
    plan_radius: float = Field(260.0, gt=0, description="§2.5, arbitrate: the radius of the leader's local "
                                                        "environment, the obstacles its planner plans around")
    plan_target: Literal["straight", "path"] = Field(
        "straight", description="§2.5, arbitrate: what the planner's search aims for: a pose escape units nearer the "
                                "goal in a straight line (straight), or by the path around the sensed obstacles "
                                "(path: the guide's distance, so a dead end along a wall is no way out)")
    plan_obstacles: Literal["sensed", "remembered"] = Field(
        "sensed", description="§2.5, arbitrate: what the planner plans around: the obstacles sensed now, within "
                              "plan_radius of the box (sensed), or every one sensed this round, forgotten where "
                              "the robots look again and it is gone (remembered)")
    plan_clearance: float = Field(15.0, ge=0, description="§2.5, arbitrate: how far the planner's guide keeps the "
                                                          "box off obstacles where it can")
    table_dtype: Literal["float64", "float32"] = "float64"
    hysteretic_beta: float = Field(0.08, ge=0, le=1, description="hysteretic Q: the rate of negative δ (< η)")
    lenient_t0: float = Field(20.0, gt=0, description="lenient Q: initial temperature T(s, a)")
    lenient_k: float = Field(2.0, gt=0, description="lenient Q: leniency ℓ = 1 − exp(−K·T)")
    lenient_decay: float = Field(0.999, gt=0, le=1, description="lenient Q: T ← decay·T on each visit")

    @model_validator(mode="before")
    @classmethod
    def _kind_defaults(cls, data: Any) -> Any:
        """Fields left out take the learner kind's own default (`KIND_DEFAULTS`)."""
        if isinstance(data, dict):
            extra = KIND_DEFAULTS.get(data.get("kind", "sqkf"), {})
            data = {**extra, **data}
        return data

    @model_validator(mode="after")
    def _check(self) -> Self:
        if self.kind == "sqkf" and self.n_robots > self.n_actions:
            raise ValueError(
                f"n_robots: SQKF excludes taken actions, so {self.n_robots} robots need at least "
                f"{self.n_robots} actions (have {self.n_actions})")
        if self.arbitrate and self.kind != "sqkf":
            raise ValueError(f"arbitrate: the learning/planning switch (§2.5) runs on the sequential (SQKF) "
                             f"protocol, not {self.kind!r}")
        if self.kind == "hysteretic" and self.hysteretic_beta >= self.learning_rate:
            raise ValueError(f"hysteretic_beta: {self.hysteretic_beta} must be below learning_rate "
                             f"{self.learning_rate} (β < α, or it is plain independent Q)")
        if self.kalman_storage == "information" and self.kalman_across_states == "carry":
            raise ValueError("kalman_storage: the information form holds the cut model only "
                             "(kalman_across_states='cut'); carry needs the covariance form")
        if self.kind == "team" and self.n_actions ** self.n_robots > 50_000_000:
            raise ValueError(f"n_robots: a team-Q joint table with {self.n_actions}^{self.n_robots} "
                             "actions per state is too large")
        return self

    def filter_storage(self, width: int) -> str:
        """How a robot with ``width`` entries per state holds its entry filter."""
        if self.kalman_storage != "auto":
            return self.kalman_storage
        from learning.learners.entry_info_arrays import MAX_WIDTH

        fits = self.kalman_across_states == "cut" and INFORMATION_WIDTH < width <= MAX_WIDTH
        return "information" if fits else "covariance"


def checked_config(given: Mapping[str, Any] | None, variant: str, fields: Mapping[str, Any]) -> LearnerConfig:
    """`LearnerConfig` of ``fields``; a bad field is reported with the file that gave it."""
    try:
        return LearnerConfig(**fields)
    except ValidationError as exc:
        where = (given or {}).get("__file__", "learner parameters")
        raise ValueError(f"{where}, learner {variant!r}: {validation_message(exc, LearnerConfig)}") from None
