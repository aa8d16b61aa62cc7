"""Robot bodies (docs/architecture.md §7): what carries out a learner's push, chosen by name (`BODIES`).
The sim body leaves it to the env's world (the kinematic response, or the physics world's
simulated robots); the Pioneer body drives a real robot (or the ARCOS emulator) there: the
two-step strategy of §6.5 on odometry: to the pose behind contact point k with the Siegwart
controller, then a push along the normal for Δt, then stop. A new backend is one factory
in `BODIES`."""

from __future__ import annotations

import math
import time
from typing import Any, Callable, Mapping, Protocol

from robot_model.control.kinematics import wrap_angle
from robot_model.control.position import PositionController
from protocol.actions import contact_point_world, push_direction_world

__all__ = ["Body", "BodyError", "SimBody", "PioneerBody", "BODIES", "make_body"]


class BodyError(Exception):
    """A body could not be brought up (no serial link, the robot did not answer)."""


class Body(Protocol):
    quick: bool  # carries a push out at once (a step may then go on where its message lands)

    def carry_out(self, action: int, box: tuple[float, float, float]) -> tuple[float, float, float]:
        """Carry out push ``action`` on the box; where the robot stands afterwards (x, y, θ)."""

    def on_lost(self, callback: Callable[[], None]) -> None:
        """Call ``callback`` if the body's link goes (the robot then stops its part)."""

    def summary(self) -> str: ...

    def close(self) -> None: ...


class SimBody:
    """The simulated robot: the env's world moves the box; the robot stands at the contact
    point of its push, facing along it (Fig 3.16)."""

    quick = True

    def carry_out(self, action: int, box: tuple[float, float, float]) -> tuple[float, float, float]:
        x, y = contact_point_world(box, action)
        dx, dy = push_direction_world(box, action)
        return x, y, math.atan2(dy, dx)

    def on_lost(self, callback: Callable[[], None]) -> None:
        pass

    def summary(self) -> str:
        return ""

    def close(self) -> None:
        pass


class PioneerBody:
    """A Pioneer through an `ArcosClient`. World units are ``mm_per_unit`` mm; the robot's
    odometry origin sits at world pose ``origin``."""

    quick = False  # it drives to the contact point and pushes for Δt: seconds

    def __init__(self, client, *, mm_per_unit: float = 10.0,  # type: ignore[no-untyped-def]
                 origin: tuple[float, float, float] = (0.0, 0.0, 0.0), standoff: float = 2.0,
                 push_speed: float = 100.0, push_time: float = 1.0, approach_timeout: float = 20.0,
                 tolerance: float = 1.0, rate: float = 10.0) -> None:
        if mm_per_unit <= 0 or push_time <= 0 or approach_timeout <= 0 or rate <= 0:
            raise ValueError("mm_per_unit, push_time, approach_timeout and rate must be > 0")
        self.client, self.mm, self.origin = client, mm_per_unit, origin
        self.standoff, self.push_speed, self.push_time = standoff, push_speed, push_time
        self.approach_timeout, self.tolerance, self.period = approach_timeout, tolerance, 1.0 / rate
        m = client.model
        self.controller = PositionController(k_rho=2.0, k_alpha=5.0, k_beta=-2.0, v_max=m.max_velocity / self.mm / 3,
                                             w_max=math.radians(m.max_rvelocity) / 3, arrive=tolerance / 2)
        self.reached: list[bool] = []
        self.fusion = None  # a pioneer.fusion.PoseFusion once the camera has seen it

    def odometry(self) -> tuple[float, float, float]:
        """Odometry in world coordinates."""
        x, y, th = self.client.pose()
        ox, oy, oth = self.origin
        c, s = math.cos(oth), math.sin(oth)
        return ox + (c * x - s * y) / self.mm, oy + (s * x + c * y) / self.mm, wrap_angle(oth + th)

    def pose(self) -> tuple[float, float, float]:
        """Where the robot is: odometry, corrected by the camera's fixes when it has any."""
        odo = self.odometry()
        if self.fusion is None:
            return odo
        return self.fusion.odometry(odo, time.time())

    def camera_fix(self, pose: tuple[float, float, float], stamp: float, confidence: float) -> bool:
        """The camera saw this robot's marker at ``pose`` in the frame taken at ``stamp``
        (wall clock); False if it was refused. Starts the fusion on the first fix."""
        if self.fusion is None:
            from pioneer.fusion import PoseFusion

            self.fusion = PoseFusion()
            self.fusion.seed((100.0, 100.0, 0.05))  # the origin given is a guess: trust the camera at once
        self.pose()  # odometry up to now first, so the history covers the frame
        return self.fusion.fix(pose, stamp, confidence)

    def carry_out(self, action: int, box: tuple[float, float, float]) -> tuple[float, float, float]:
        cx, cy = contact_point_world(box, action)
        nx, ny = push_direction_world(box, action)
        goal = (cx - self.standoff * nx, cy - self.standoff * ny, math.atan2(ny, nx))
        deadline = time.monotonic() + self.approach_timeout
        reached = False
        while time.monotonic() < deadline:  # step 1: move to the pose (L = I)
            pose = self.pose()
            if math.hypot(goal[0] - pose[0], goal[1] - pose[1]) < self.tolerance and \
                    abs(wrap_angle(goal[2] - pose[2])) < 0.1:
                reached = True
                break
            v, w = self.controller.command(pose, goal)
            self.client.set_velocity(v * self.mm, math.degrees(w))
            time.sleep(self.period)
        self.reached.append(reached)
        end = time.monotonic() + self.push_time
        while time.monotonic() < end:  # step 2: push along the normal (the force is the motors')
            self.client.set_velocity(self.push_speed, 0.0)
            time.sleep(self.period)
        self.client.stop()
        return self.pose()

    def on_lost(self, callback: Callable[[], None]) -> None:
        self.client.on_link_lost = callback

    def summary(self) -> str:
        said = f"{sum(self.reached)}/{len(self.reached)} sites reached on the Pioneer"
        if self.fusion is not None:
            said += f", {self.fusion.fixes} camera fixes ({self.fusion.refused} refused)"
        return said

    def close(self) -> None:
        self.client.close()


def _pioneer(options: Mapping[str, Any]) -> PioneerBody:
    """``port`` (a serial device or an emulator's pty), ``model``, ``mm_per_unit``, ``origin``."""
    from pioneer.client import ArcosClient, ArcosError

    if not options.get("port"):
        raise ValueError("--backend pioneer needs --port (a serial device, or the pty sqkf pioneer-emulator prints)")
    client = ArcosClient(options["port"], options.get("model", "p3dx"))
    try:
        client.connect()
        client.enable()
    except ArcosError as exc:
        client.close()
        raise BodyError(str(exc)) from exc
    return PioneerBody(client, mm_per_unit=options.get("mm_per_unit", 10.0),
                       origin=options.get("origin", (0.0, 0.0, 0.0)))


BODIES: dict[str, Callable[[Mapping[str, Any]], Body]] = {"sim": lambda _options: SimBody(), "pioneer": _pioneer}


def make_body(name: str, options: Mapping[str, Any] | None = None) -> Body:
    """The body backend called ``name`` (`BODIES`), built from its options."""
    factory = BODIES.get(name)
    if factory is None:
        raise ValueError(f"backend {name!r}: not a body backend (known: {', '.join(sorted(BODIES))})")
    return factory(options or {})
