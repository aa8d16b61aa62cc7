"""A Pioneer's pose from odometry corrected by the overhead camera (issue #20; the thesis's
lab used its camera for the robots' poses, §6.3): dead reckoning between frames, and each
camera fix of the robot's own marker pulling the estimate toward what the camera saw.

The fused pose moves by odometry's own increments, taken in the robot's frame, so a
corrected heading also corrects the motion after it. Its uncertainty grows with the
distance and turn driven (odometry drifts with them) and each fix shrinks it, weighted by
the fix's confidence: a Kalman update per component. A fix describes the robot when its
frame was taken, not when it arrived, so it is compared with the fused pose of that time
(a short history) and the correction is carried forward through the motion since. A fix
far from the estimate (another robot's marker, a false blob) is refused. Without fixes the
fused pose is odometry alone.
"""

from __future__ import annotations

import math
import threading
from collections import deque

from robot_model.control.kinematics import wrap_angle

__all__ = ["PoseFusion", "compose", "relative"]

Pose = tuple[float, float, float]
_LEVER = 40.0  # world units: a wheel's distance error over this much track turns the heading by a radian


def compose(a: Pose, b: Pose) -> Pose:
    """``a ∘ b``: pose ``b`` (in ``a``'s frame) in the world."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], wrap_angle(a[2] + b[2])


def relative(a: Pose, b: Pose) -> Pose:
    """``a⁻¹ ∘ b``: pose ``b`` in ``a``'s frame."""
    c, s = math.cos(a[2]), math.sin(a[2])
    dx, dy = b[0] - a[0], b[1] - a[1]
    return c * dx + s * dy, -s * dx + c * dy, wrap_angle(b[2] - a[2])


class PoseFusion:
    """Feed it `odometry` (world-frame odometry poses, as they come) and `fix` (camera poses
    of the robot's marker); read `pose`. Thread-safe: fixes arrive on a bus thread."""

    def __init__(self, camera_sigma: float = 1.5, drift: float = 0.05, turn_drift: float = 0.05,
                 gate: float = 30.0, history: float = 3.0, lost_after: float = 2.0) -> None:
        if camera_sigma <= 0 or drift < 0 or turn_drift < 0 or gate <= 0 or history <= 0:
            raise ValueError("camera_sigma, gate and history must be > 0; drift and turn_drift >= 0")
        self.camera_sigma, self.drift, self.turn_drift = camera_sigma, drift, turn_drift
        self.gate, self.history_s, self.lost_after = gate, history, lost_after
        self._odo: Pose | None = None
        self._fused: Pose | None = None
        self._var = [0.0, 0.0, 0.0]  # variance of x, y (world units²) and θ (rad²)
        self._history: deque[tuple[float, Pose]] = deque()
        self._last_fix: float | None = None
        self.fixes = self.refused = 0
        self._lock = threading.Lock()

    def odometry(self, pose: Pose, t: float) -> Pose:
        """Odometry's pose at time ``t``; returns the fused pose."""
        with self._lock:
            if self._odo is None or self._fused is None:
                self._odo = self._fused = pose
            else:
                step = relative(self._odo, pose)
                self._odo, self._fused = pose, compose(self._fused, step)
                dist, turn = math.hypot(step[0], step[1]), abs(step[2])
                # drift is systematic (a wheel's diameter, its slip): the error's spread grows
                # with the distance and turn themselves, not with their square roots
                grows = (self.drift * dist, self.drift * dist, self.turn_drift * turn + self.drift * dist / _LEVER)
                self._var = [(math.sqrt(v) + g) ** 2 for v, g in zip(self._var, grows)]
            self._history.append((t, self._fused))
            while self._history and self._history[0][0] < t - self.history_s:
                self._history.popleft()
            return self._fused

    def fix(self, seen: Pose, t: float, confidence: float = 1.0) -> bool:
        """A camera pose of the marker at frame time ``t``; False if refused (too far off, too
        old for the history, or before any odometry). A frame older than the history is taken
        as of its oldest entry."""
        with self._lock:
            if self._fused is None or not self._history or t < self._history[0][0] - self.history_s:
                self.refused += 1
                return False
            then = self._at(t)  # the fused pose when the frame was taken
            innovation = (seen[0] - then[0], seen[1] - then[1], wrap_angle(seen[2] - then[2]))
            if math.hypot(innovation[0], innovation[1]) > self.gate + 3 * math.sqrt(self._var[0] + self._var[1]):
                self.refused += 1
                return False
            r_xy = (self.camera_sigma / max(confidence, 0.05)) ** 2
            r_th = (math.radians(2.0) / max(confidence, 0.05)) ** 2
            gains = [v / (v + r) for v, r in zip(self._var, (r_xy, r_xy, r_th))]
            corrected = (then[0] + gains[0] * innovation[0], then[1] + gains[1] * innovation[1],
                         wrap_angle(then[2] + gains[2] * innovation[2]))
            shift = compose(corrected, relative(then, (0.0, 0.0, 0.0)))  # corrected ∘ then⁻¹
            self._fused = compose(shift, self._fused)
            self._history = deque((ht, compose(shift, hp) if ht >= t else hp) for ht, hp in self._history)
            self._var = [v * (1 - g) for v, g in zip(self._var, gains)]
            self._last_fix = t
            self.fixes += 1
            return True

    def _at(self, t: float) -> Pose:
        """The fused pose at time ``t``, between the two history entries round it."""
        before = self._history[0]
        for after in self._history:
            if after[0] >= t:
                if after is before or after[0] == before[0]:
                    return after[1]
                f = (t - before[0]) / (after[0] - before[0])
                (x0, y0, a0), (x1, y1, a1) = before[1], after[1]
                return x0 + f * (x1 - x0), y0 + f * (y1 - y0), wrap_angle(a0 + f * wrap_angle(a1 - a0))
            before = after
        return before[1]

    def pose(self) -> Pose | None:
        with self._lock:
            return self._fused

    def lost(self, now: float) -> bool:
        """No fix within ``lost_after`` s: the pose is odometry's alone since then."""
        return self._last_fix is None or now - self._last_fix > self.lost_after

    def seed(self, variance: tuple[float, float, float]) -> None:
        """Start uncertain (the odometry origin is only a guess): the first fixes count fully."""
        with self._lock:
            self._var = list(variance)
