"""World configuration (docs/architecture.md §3), validated at construction so a bad value fails
at once with the field's name rather than deep inside a run."""

from __future__ import annotations

from typing import Self

from pydantic import BaseModel, ConfigDict, Field, model_validator

__all__ = ["WorldConfig", "PhysicsParams", "FixedLayout", "WORLD_BACKENDS"]

# the world backends by name, made by `world.backends.make_world`; a new backend is its module and a line here
WORLD_BACKENDS: dict[str, str] = {
    "kinematic": "world.kinematic:World",  # eq 3.12-3.14: the default, and what the trainer runs
    "physics": "world.physics:PhysicsWorld",  # pymunk: a massive box, friction, robots that drive and push
}


class PhysicsParams(BaseModel):
    """The pymunk world's constants (``backend="physics"``); units as the world's, seconds, mass units."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    dt: float = Field(1 / 60, gt=0, le=0.1, description="simulation step")
    control_dt: float = Field(0.1, gt=0, le=1.0, description=(
        "period of the robots' drive controllers (going to a site, touching, holding still): the "
        "Pioneer's 100 ms server-information cycle (docs/architecture.md §7); the physics steps at dt in "
        "between, and the force servo of the push runs at dt"))
    box_mass: float = Field(10.0, gt=0)
    ground_friction: float = Field(1.5, ge=0, description="μ·g: friction force per unit mass (one robot's "
                                   "F = 10 cannot move the 10-mass box alone: 15 > 10)")
    robot_mass: float = Field(1.0, gt=0)
    motor_force: float = Field(200.0, gt=0, description="a robot's drive force limit while moving to its site")
    robot_speed: float = Field(60.0, gt=0, description="top speed, units per second")
    robot_turn_rate: float = Field(3.0, gt=0, description="top turn rate, rad/s")
    contact_friction: float = Field(0.6, ge=0)
    standoff: float = Field(15.0, gt=0, description="clearance of the path around the box beyond its corners")
    gap: float = Field(0.5, ge=0, description="distance from the box face at a push site")
    site_tolerance: float = Field(2.0, gt=0)
    avoid_reach: float = Field(12.0, gt=0, description="an obstacle this close ahead triggers Obstacle Avoidance")
    touch_speed: float = Field(5.0, gt=0, description="speed of the last approach until the robot touches the box")
    touch_force: float = Field(2.0, gt=0, description="drive force while touching: too weak to move the box")
    approach_timeout: float = Field(20.0, gt=0, description="simulated seconds for each robot to reach its site")
    push_time: float = Field(1.5, gt=0, description="Δt of the constant-force push")
    force_gain: float = Field(0.5, ge=0, description="K_f of the hybrid controller's force loop (§6.5)")
    settle_time: float = Field(2.0, ge=0, description="simulated seconds for the box to come to rest")
    search: bool = Field(False, description="§3.3.3: robots start scattered and wander until one sees the box")
    sight: float = Field(150.0, gt=0, description="how far a robot's camera sees the box (search)")
    search_timeout: float = Field(300.0, gt=0, description="simulated seconds of wandering at most")


class FixedLayout(BaseModel):
    """A constructed scenario every round starts from (e.g. the trap of Fig 2.3)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    box: tuple[float, float, float]
    goal: tuple[float, float]
    obstacles: tuple[tuple[float, float, float], ...] = ()


class WorldConfig(BaseModel):
    """Everything that defines the box-pushing world and its reward (thesis §3.4.2–3.4.4)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    width: float = Field(950.0, gt=0, description="world size along x")
    height: float = Field(700.0, gt=0, description="world size along y")
    box_length: float = Field(120.0, gt=0, description="box side along its own x-axis")
    box_width: float = Field(80.0, gt=0, description="box side along its own y-axis")
    n_robots: int = Field(3, ge=1, le=20)
    forces: tuple[float, ...] | None = Field(None, description="push force per robot; default 10 each")
    robot_radius: float = Field(2.0, gt=0)
    n_obstacles: int = Field(11, ge=0, le=200)
    obstacle_radius_min: float = Field(10.0, gt=0)
    obstacle_radius_max: float = Field(35.0, gt=0)
    removable_fraction: float = Field(0.3, ge=0, le=1, description="share of obstacles flagged removable (§3.3)")
    dynamic_rate: float = Field(
        0.0, ge=0, le=1, description="per-step probability that each removable obstacle appears/disappears"
    )
    reward_bias: float = Field(0.0, ge=0, description=(
        "σ of a random walk b added to the global reward the robots receive (eq 4.3-4.4's noise, "
        "restarted at 0 each round): the case the Kalman filter of §4.2.2 is built for; 0: none"))
    goal_tolerance: float = Field(20.0, gt=0, description="box centre within this distance of the goal ends the round")
    min_goal_distance: float = Field(250.0, ge=0, description="minimum start distance between box centre and goal")
    detection_radius: float = Field(72.0, gt=0, description="R of §3.5.2")
    max_steps: int = Field(5000, ge=1)
    c_f: float = Field(0.2, gt=0, description="eq 3.12-3.13 translation coefficient")
    c_t: float = Field(0.02, ge=0, description="eq 3.14 rotation coefficient, degrees per unit torque")
    c_d: float = Field(0.5, ge=0, description="eq 3.15 distance coefficient")
    weights: tuple[float, float, float] = Field((0.7, 0.05, 0.25), description="w1..w3 of eq 3.18")
    random_heading: bool = Field(False, description="draw the start heading of the box uniformly")
    backend: str = Field("kinematic", description="a world backend of `WORLD_BACKENDS`: kinematic "
                                                  "(eq 3.12-3.14, training) or physics (the pymunk world)")
    physics: PhysicsParams = PhysicsParams()
    fixed_layout: FixedLayout | None = Field(None, description="start every round from this layout")
    solvable_layouts: bool = Field(False, description=(
        "draw a round's layout again where the box cannot reach the goal at all (even its inscribed disc is cut "
        "off); the other rounds' layouts stay as they are"))

    @model_validator(mode="after")
    def _check(self) -> Self:
        if self.backend not in WORLD_BACKENDS:
            raise ValueError(f"backend: {self.backend!r} is not one of {', '.join(WORLD_BACKENDS)}")
        if self.forces is not None:
            if len(self.forces) != self.n_robots:
                raise ValueError(f"forces: {len(self.forces)} values given for n_robots={self.n_robots}")
            if any(f <= 0 for f in self.forces):
                raise ValueError("forces: every push force must be > 0")
        if self.obstacle_radius_max < self.obstacle_radius_min:
            raise ValueError("obstacle_radius_max: must be >= obstacle_radius_min")
        if any(w < 0 for w in self.weights):
            raise ValueError("weights: w1..w3 must be >= 0")
        if self.box_length >= self.width or self.box_width >= self.height:
            raise ValueError("box_length/box_width: the box must fit inside the world")
        if self.reward_bias > 0 and self.backend != "kinematic":
            raise ValueError("reward_bias: the drifting reward offset is a kinematic-world experiment")
        return self

    def robot_forces(self) -> tuple[float, ...]:
        """The push force of each robot (thesis default F_i = 10, §3.5.3.4)."""
        return self.forces if self.forces is not None else (10.0,) * self.n_robots
