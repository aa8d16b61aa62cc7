"""The physics world backend (pymunk): the box as a rigid body with mass and ground
friction, static disc obstacles, walls, and robots as bodies that drive and push.

Top-down, so friction with the ground is modelled as pymunk's examples do it: a pivot
and a gear joint to the static body with no bias and a force / torque cap of μ·m·g
(the friction force can never exceed what is needed to stop the body). A robot drives by
a kinematic control body that it follows through a force-limited pivot (its motors) and
gear (its heading); the control body moves with the (v, ω) of the Siegwart controller
(§2.7.2) along waypoints that keep clear of the box. Then it pushes: the two-step
strategy of §6.5, move to the pose, then a constant force F along the push normal for
``push_time`` seconds, the heading held.

A learner's action k therefore means what it means on the physical robots: go to
contact point k, push along its normal with force F for Δt (docs/architecture.md §7). The reward is
the same eq 3.15–3.18 as in the kinematic world, from the box poses before and after.
Each robot's group behaviour is tracked by the transport FSA (Fig 2.10).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
import pymunk

from world.config import WorldConfig
from world.dynamics import net_push
from world.kernel import toggle_obstacles
from world.reward import step_reward
from robot_model.behaviours.core import Status
from robot_model.behaviours.fsa import FsaRun
from robot_model.behaviours.navigate import AVOIDING, navigation, stimuli
from robot_model.behaviours.search import Wander
from robot_model.behaviours.signal import Signal, TeamBoard
from robot_model.behaviours.transport import TRANSPORT_FSA
from robot_model.control.hybrid import PUSH, HybridController
from robot_model.control.kinematics import wrap_angle
from robot_model.control.position import PositionController
from world.kinematic import StepResult, World
from protocol.actions import box_to_world, push_direction_world

__all__ = ["PhysicsWorld", "StepTrace"]

_BOX, _OBSTACLE, _ROBOT, _WALL = 1, 2, 3, 4


@dataclass
class StepTrace:
    """What happened inside one physics step, for tests and the monitor."""

    sim_time: float = 0.0
    substeps: int = 0
    reached_sites: list[bool] = field(default_factory=list)
    collided: bool = False  # the box touched an obstacle while being carried
    contact_force: list[float] = field(default_factory=list)  # each robot's mean push force on the box


class PhysicsWorld(World):
    """A `World` whose box response is simulated; layouts, rounds and rewards as in `World`.

    The simulated robots run the robot model (`robot_model`: behaviours and
    control) here, inside the env's world."""

    step_is_quick = False  # robots drive and push for simulated seconds: the env steps it on a thread of its own

    def __init__(self, config: WorldConfig | None = None, seed: int | None = None) -> None:
        super().__init__(config, seed)
        p = self.config.physics
        self.p = p
        self.controller = PositionController(k_rho=1.0, k_alpha=3.0, k_beta=-1.0, v_max=p.robot_speed,
                                             w_max=p.robot_turn_rate, arrive=0.5)
        self.hybrid = HybridController(kp=(0.0, 2.0, 1.0), kf=p.force_gain)
        self.space: pymunk.Space | None = None
        self.last_trace = StepTrace()
        self.fsa: list[FsaRun] = []
        self.leader: int | None = None  # the robot that found the box (§3.3.3)
        self.navigators = [navigation() for _ in range(self.config.n_robots)]
        self.search_time = 0.0

    # -- building the space ----------------------------------------------------------
    def reset(self, seed: int | None = None):  # type: ignore[no-untyped-def]
        obs = super().reset(seed)
        self._build()
        return obs

    def _friction(self, body: pymunk.Body, mass: float, reach: float) -> None:
        space = self.space
        assert space is not None
        pivot = pymunk.PivotJoint(space.static_body, body, (0, 0), (0, 0))
        pivot.max_bias, pivot.max_force = 0.0, self.p.ground_friction * mass
        gear = pymunk.GearJoint(space.static_body, body, 0.0, 1.0)
        gear.max_bias, gear.max_force = 0.0, self.p.ground_friction * mass * reach
        space.add(pivot, gear)

    def _build(self) -> None:
        cfg, p = self.config, self.p
        space = self.space = pymunk.Space()
        space.gravity = (0.0, 0.0)
        space.iterations = 20
        w, h = cfg.width, cfg.height
        for a, b in (((0, 0), (w, 0)), ((w, 0), (w, h)), ((w, h), (0, h)), ((0, h), (0, 0))):
            seg = pymunk.Segment(space.static_body, a, b, 1.0)
            seg.collision_type, seg.friction = _WALL, 0.5
            space.add(seg)
        self._obstacle_shapes: list[pymunk.Circle] = []
        for (ox, oy, r) in self.obstacles:
            c = pymunk.Circle(space.static_body, float(r), (float(ox), float(oy)))
            c.collision_type, c.friction = _OBSTACLE, 0.5
            self._obstacle_shapes.append(c)
        self._sync_obstacles()
        hl, hw = cfg.box_length / 2, cfg.box_width / 2
        self.box = pymunk.Body(p.box_mass, pymunk.moment_for_box(p.box_mass, (cfg.box_length, cfg.box_width)))
        self.box.position, self.box.angle = (float(self.pose[0]), float(self.pose[1])), float(self.pose[2])
        shape = pymunk.Poly.create_box(self.box, (cfg.box_length, cfg.box_width))
        shape.collision_type, shape.friction = _BOX, p.contact_friction
        space.add(self.box, shape)
        self._friction(self.box, p.box_mass, 0.5 * math.hypot(hl, hw))
        self.robots: list[pymunk.Body] = []
        self.controls: list[pymunk.Body] = []
        self._motors: list[tuple[pymunk.PivotJoint, pymunk.GearJoint]] = []
        ring = math.hypot(hl, hw) + p.standoff + cfg.robot_radius
        for i in range(cfg.n_robots):  # start spread on a ring around the box
            ang = 2 * math.pi * i / cfg.n_robots
            body = pymunk.Body(p.robot_mass, pymunk.moment_for_circle(p.robot_mass, 0, cfg.robot_radius))
            body.position = (float(self.pose[0] + ring * math.cos(ang)), float(self.pose[1] + ring * math.sin(ang)))
            body.angle = ang + math.pi
            circle = pymunk.Circle(body, cfg.robot_radius)
            circle.collision_type, circle.friction = _ROBOT, p.contact_friction
            control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
            control.position, control.angle = body.position, body.angle
            pivot = pymunk.PivotJoint(control, body, (0, 0), (0, 0))
            pivot.max_bias, pivot.max_force = 0.0, p.motor_force
            gear = pymunk.GearJoint(control, body, 0.0, 1.0)
            gear.error_bias, gear.max_bias, gear.max_force = 0.0, 10.0, p.motor_force * 10.0
            space.add(body, circle, control, pivot, gear)
            self.robots.append(body)
            self.controls.append(control)
            self._motors.append((pivot, gear))
        self._box_hit = False

        def box_hits(arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
            self._box_hit = True

        space.on_collision(_BOX, _OBSTACLE, begin=box_hits)
        space.on_collision(_BOX, _WALL, begin=box_hits)
        self.fsa = [FsaRun(TRANSPORT_FSA) for _ in range(cfg.n_robots)]
        if p.search:
            self._search()
        else:
            self.leader, self.search_time = 0, 0.0
            for run in self.fsa:  # the box is in view from the start ring: found and measured
                run.feed_all(["blobs_seen", "object_located"])

    def set_layout(self, box, goal, obstacles, removable=None) -> None:  # type: ignore[no-untyped-def]
        super().set_layout(box, goal, obstacles, removable)
        self._build()

    def _search(self) -> None:
        """§3.3.3: scatter the robots, wander until one sees the box; it broadcasts, it leads."""
        cfg, p = self.config, self.p
        rng = np.random.default_rng([int(x) for x in np.atleast_1d(self._seq.entropy)] + [self._round, 33])
        far = math.hypot(cfg.box_length, cfg.box_width) / 2 + p.sight  # start out of sight of the box
        for body, control in zip(self.robots, self.controls):
            for _ in range(1000):
                x, y = rng.uniform(10, cfg.width - 10), rng.uniform(10, cfg.height - 10)
                if self._free_point(x, y) and math.hypot(x - self.pose[0], y - self.pose[1]) > far:
                    break
            body.position = control.position = (float(x), float(y))
            body.angle = control.angle = float(rng.uniform(-math.pi, math.pi))
        walkers = [Wander(rng, 0.5 * p.robot_speed, p.robot_turn_rate) for _ in self.robots]
        t, trace = 0.0, StepTrace()
        self.leader = None
        while self.leader is None and t < p.search_timeout:
            for i, (body, control) in enumerate(zip(self.robots, self.controls)):
                bumped = []
                body.each_arbiter(lambda arb: bumped.append(True))
                v, w = walkers[i].command(body.angle, bool(bumped))
                control.position, control.angle = body.position, body.angle
                control.velocity, control.angular_velocity = (v * math.cos(body.angle), v * math.sin(body.angle)), w
            self._simulate(p.dt, trace)
            t += p.dt
            seen = [i for i, b in enumerate(self.robots) if math.dist(b.position, self.box.position) < p.sight]
            if seen:
                self.leader = seen[0]
        self.search_time = t
        for c in self.controls:
            c.velocity, c.angular_velocity = (0.0, 0.0), 0.0
        if self.leader is not None:  # the finder broadcasts the box's pose: every robot has it
            for run in self.fsa:
                run.feed_all(["blobs_seen", "object_located"])

    def _sync_obstacles(self) -> None:
        """Obstacles that come and go (§4.3) join or leave the space."""
        assert self.space is not None
        self._present = [(float(o[0]), float(o[1]), float(o[2])) for o, on in zip(self.obstacles, self.active)
                         if on]  # (x, y, r) of the obstacles there now, for planning and avoidance
        present = set(self.space.shapes)
        for c, on in zip(self._obstacle_shapes, self.active):
            if on and c not in present:
                self.space.add(c)
            elif not on and c in present:
                self.space.remove(c)

    # -- one learning step ----------------------------------------------------------
    def _site(self, k: int) -> tuple[tuple[float, float, float], tuple[float, float]]:
        """The pose to push from for action k (off the contact point along the normal), and the normal."""
        pose = (self.box.position.x, self.box.position.y, self.box.angle)
        cx, cy = box_to_world(pose, tuple(self.contacts[k]))
        nx, ny = push_direction_world(pose, k)
        back = self.config.robot_radius + self.p.gap
        return (cx - back * nx, cy - back * ny, math.atan2(ny, nx)), (nx, ny)

    def _waypoints(self, i: int, site: tuple[float, float, float]) -> list[tuple[float, float, float]]:
        """Around the box on a safe ring to the site's bearing, then in (the box stays untouched)."""
        cfg = self.config
        bx, by = self.box.position
        ring = math.hypot(cfg.box_length / 2, cfg.box_width / 2) + self.p.standoff + cfg.robot_radius
        rx, ry = self.robots[i].position
        if math.hypot(site[0] - rx, site[1] - ry) < self.p.standoff:  # already at that face: straight in
            return [site]
        ring += 4 * cfg.robot_radius + 6.0  # a lane outside where robots wait at the start
        a0, a1 = math.atan2(ry - by, rx - bx), math.atan2(site[1] - by, site[0] - bx)
        short = wrap_angle(a1 - a0)
        best: list[tuple[float, float, float]] = []
        best_blocked = math.inf
        for sweep in (short, short - math.copysign(2 * math.pi, short) if short else 0.0):  # either way round
            pts = []
            n = max(1, int(abs(sweep) / (math.pi / 6)))
            for j in range(1, n + 1):
                a = a0 + sweep * j / n
                pts.append((bx + ring * math.cos(a), by + ring * math.sin(a), a + math.copysign(math.pi / 2, sweep)))
            free = [q for q in pts if self._free_point(q[0], q[1], self.p.avoid_reach)]
            blocked = len(pts) - len(free)
            if blocked < best_blocked:  # the way with fewer waypoints in walls or obstacles, those left out
                best, best_blocked = free, blocked
        if self._free_point(bx + ring * math.cos(a1), by + ring * math.sin(a1), self.p.avoid_reach):
            best.append((bx + ring * math.cos(a1), by + ring * math.sin(a1), site[2]))
        best.append(site)
        return best

    def _free_point(self, x: float, y: float, margin: float = 1.0) -> bool:
        """Room for a robot at (x, y), ``margin`` to spare: inside the walls, clear of every present obstacle."""
        r = self.config.robot_radius + margin
        if not (r <= x <= self.config.width - r and r <= y <= self.config.height - r):
            return False
        return all(math.hypot(x - ox, y - oy) > orad + r for ox, oy, orad in self._present)

    def _drive(self, i: int, goal: tuple[float, float, float], final: bool) -> bool:
        """Set robot i's control body from the controller; True once at the goal (a waypoint
        on the way needs only its position, the site its heading too)."""
        body, control = self.robots[i], self.controls[i]
        pose = (body.position.x, body.position.y, body.angle)
        v, w = self.controller.command(pose, goal)
        if not final:  # on the way: Obstacle Avoidance subsumes Move to a Location (Fig 2.10)
            others = self._present + [(b.position.x, b.position.y, self.config.robot_radius)
                                      for j, b in enumerate(self.robots) if j != i]
            nav = self.navigators[i]
            response = nav.respond(stimuli(pose[:2], pose[2], goal, others, self.p.avoid_reach))
            fsa = self.fsa[i]
            if nav.winner == AVOIDING and response is not None:
                fsa.feed("obstacle_near")
                err = wrap_angle(math.atan2(response.y, response.x) - pose[2])
                v, w = 0.5 * self.p.robot_speed * max(0.0, math.cos(err)), self.controller.k_alpha * err
                w = max(-self.p.robot_turn_rate, min(self.p.robot_turn_rate, w))
            else:
                fsa.feed("path_clear")
        control.velocity = (v * math.cos(body.angle), v * math.sin(body.angle))
        control.angular_velocity = w
        control.position = body.position  # the motors act on velocity, not on a drifting target
        control.angle = body.angle
        off = math.hypot(goal[0] - pose[0], goal[1] - pose[1])
        if not final:  # a waypoint on the way counts as passed within one control tick's travel
            return off < max(3 * self.p.site_tolerance, 1.5 * self.p.robot_speed * self.p.control_dt)
        return off < self.p.site_tolerance and abs(wrap_angle(goal[2] - pose[2])) < 0.1

    def _box_frame(self, point) -> tuple[float, float]:  # type: ignore[no-untyped-def]
        local = self.box.world_to_local(point)
        return float(local.x), float(local.y)

    def _contact_force(self, i: int, normal: tuple[float, float], dt: float) -> float:
        """The force robot i exerts on the box along ``normal``, from the last step's contact impulses."""
        total = [0.0]

        def add(arb: pymunk.Arbiter) -> None:
            if self.box in (arb.bodies[0], arb.bodies[1]):
                j = arb.total_impulse
                total[0] += abs(j.x * normal[0] + j.y * normal[1]) / dt

        self.robots[i].each_arbiter(add)
        return total[0]

    def _push(self, i: int, k: int, hold_along_face: float, dt: float) -> float:
        """One control tick of the push: the hybrid controller's (n, t, θ) command as a force
        along the normal, a force along the face and the heading the gear holds."""
        body = self.robots[i]
        site, (nx, ny) = self._site(k)
        tx, ty = -ny, nx
        side_face = abs(self.directions[k][0]) > 0.5  # pushing along the box's x: the face runs along its y
        local = self._box_frame(body.position)
        err_face = hold_along_face - (local[1] if side_face else local[0])
        axis = self.box.local_to_world((0.0, 1.0) if side_face else (1.0, 0.0)) - self.box.position
        err_t = err_face * (axis.x * tx + axis.y * ty)  # the face's axis and t may point opposite ways
        err_th = wrap_angle(site[2] - body.angle)
        measured = self._contact_force(i, (nx, ny), dt)
        u = self.hybrid.command(PUSH, np.array([0.0, err_t, err_th]), float(self.forces[i]), measured)
        u_n = min(max(u[0], 0.0), 2.0 * float(self.forces[i]))  # a robot pushes, never pulls, within its motors
        body.apply_force_at_world_point((u_n * nx + u[1] * tx, u_n * ny + u[1] * ty), body.position)
        self.controls[i].position, self.controls[i].angle = body.position, body.angle + u[2]
        return measured

    def _touching_box(self, i: int) -> bool:
        touching = []
        self.robots[i].each_arbiter(lambda arb: touching.append(self.box in (arb.bodies[0], arb.bodies[1])))
        return any(touching)

    def _touch(self, arr: np.ndarray, present: list[int], trace: StepTrace) -> None:
        p = self.p
        for i in range(self.config.n_robots):
            self._motors[i][0].max_force = p.touch_force
        t = 0.0
        while t < 2.0:
            moving = False
            for i in present:
                k = arr[i]
                site, (nx, ny) = self._site(int(k))
                c = self.controls[i]
                c.position, c.angle = self.robots[i].position, site[2]
                if self._touching_box(i):
                    c.velocity = (0.0, 0.0)
                else:
                    c.velocity, moving = (p.touch_speed * nx, p.touch_speed * ny), True
            if not moving:
                break
            t += self._tick(trace)

    def _hold(self, i: int) -> None:
        """Robot i stands still where it is, facing as it faces (its motors brake)."""
        c, body = self.controls[i], self.robots[i]
        c.velocity, c.angular_velocity = (0.0, 0.0), 0.0
        c.position, c.angle = body.position, body.angle

    def _tick(self, trace: StepTrace) -> float:
        """One period of the drive controllers: the physics steps at dt until it is over; the
        simulated seconds it took."""
        assert self.space is not None
        n, dt, step = max(1, round(self.p.control_dt / self.p.dt)), self.p.dt, self.space.step
        for _ in range(n):
            step(dt)
        trace.sim_time += n * dt
        trace.substeps += n
        return n * dt

    def _simulate(self, dt: float, trace: StepTrace) -> None:
        assert self.space is not None
        self.space.step(dt)
        trace.sim_time += dt
        trace.substeps += 1

    def step(self, actions: Sequence[int]) -> StepResult:
        if self.layout is None or self.space is None:
            raise RuntimeError("step() before reset()")
        arr = self.validate_actions(actions, allow_absent=True)
        present = [i for i, k in enumerate(arr) if k >= 0]  # a robot out of the team (−1) stays parked
        forces = np.where(arr >= 0, self.forces, 0.0)
        arr = np.where(arr >= 0, arr, 0)
        cfg, p = self.config, self.p
        dt = p.dt
        trace = StepTrace()
        x0, y0, a0 = float(self.box.position.x), float(self.box.position.y), float(self.box.angle)
        # 1. assume formation (Move to a Location, Fig 2.10): routes planned together, robots
        #    moved one at a time, nearest first, so that they never meet on the way (§5.5)
        plans = {i: self._waypoints(i, self._site(int(arr[i]))[0]) for i in present}
        order = sorted(present, key=lambda i: math.dist(self.robots[i].position, plans[i][-1][:2]))
        done = [i not in plans for i in range(cfg.n_robots)]
        for i in order:
            for j in range(cfg.n_robots):  # the others hold still where they are
                if j != i:
                    self._hold(j)
            t = 0.0
            while not done[i] and t < p.approach_timeout:
                if self._drive(i, plans[i][0], final=len(plans[i]) == 1):
                    plans[i].pop(0)
                    done[i] = not plans[i]
                t += self._tick(trace)
            self.controls[i].velocity, self.controls[i].angular_velocity = (0.0, 0.0), 0.0
        trace.reached_sites = list(done)
        board, team = TeamBoard(), frozenset(present)
        signals = [Signal(i, team, board) for i in present]
        for run in self.fsa:
            run.feed("path_clear")
            run.feed("at_location")
        for sig in signals:  # each signals it is in place (one that timed out waits where it stands)
            sig.tick()
        if all(sig.tick() is Status.SUCCESS for sig in signals):  # then all see the whole formation
            for run in self.fsa:
                run.feed("all_in_formation")
        # 2. carry: close the last gap gently until touching (too weakly to move the box), then
        #    hybrid force/position control (§6.5, L = PUSH): the contact force held at F along
        #    the push normal, the position along the face and the heading held where they were
        self._touch(arr, present, trace)
        self._box_hit = False
        for i in range(cfg.n_robots):
            self._motors[i][0].max_force = 0.0  # the pivot lets go; the gear still holds the heading
            self.controls[i].velocity, self.controls[i].angular_velocity = (0.0, 0.0), 0.0
        holds = [self._box_frame(self.robots[i].position)[1 if abs(self.directions[int(k)][0]) > 0.5 else 0]
                 for i, k in enumerate(arr)]  # where on its face each robot pushes
        t, felt = 0.0, [[] for _ in range(cfg.n_robots)]
        while t < p.push_time:
            for i in present:
                force = self._push(i, int(arr[i]), holds[i], dt)
                if t > p.push_time / 2:  # once the box is under way
                    felt[i].append(force)
            self._simulate(dt, trace)
            t += dt
        trace.contact_force = [float(np.mean(f)) if f else 0.0 for f in felt]
        for i in range(cfg.n_robots):
            self._motors[i][0].max_force = p.motor_force
        for i in range(cfg.n_robots):  # 3. let the box come to rest on its friction
            self._hold(i)
        t = 0.0
        while t < p.settle_time and self.box.velocity.length > 1e-3:
            t += self._tick(trace)
        trace.collided = self._box_hit
        x1, y1, a1 = float(self.box.position.x), float(self.box.position.y), float(self.box.angle)
        self.pose[:] = (x1, y1, a1)
        self.steps += 1
        # the reward of eq 3.15-3.18, as in the kinematic world
        fx, fy, _ = net_push(arr, forces, self.contacts, self.directions)
        c, s = math.cos(a0), math.sin(a0)
        reward, r_d, r_r, r_o, d_new = step_reward((x0, y0, a0), (x1, y1, a1), float(self.goal[0]),
                                                   float(self.goal[1]), c * fx - s * fy, s * fx + c * fy, cfg.c_d,
                                                   cfg.detection_radius, tuple(cfg.weights), self.obstacles,
                                                   self.active)
        reached = d_new <= cfg.goal_tolerance
        changed = self._toggle()
        for run in self.fsa:
            run.feed("collision" if trace.collided else "goal_reached" if reached else "push_done")
        self.last_trace = trace
        return StepResult(
            reward=reward, r_distance=r_d, r_rotation=r_r,
            r_obstacle=r_o, moved=math.hypot(x1 - x0, y1 - y0) > 1e-6 or abs(a1 - a0) > 1e-6, reached=reached,
            truncated=(not reached) and self.steps >= cfg.max_steps, distance=d_new, obstacles_changed=changed)

    def _toggle(self) -> int:
        changed = toggle_obstacles(self.pose, self.obstacles, self.active, self.removable, self.goal, self.params,
                                   self.rng_state)
        if changed:
            self._sync_obstacles()
        return changed
