"""A Pioneer's pose from odometry corrected by the overhead camera (issue #20; the thesis's
lab tracked its robots with the camera, §5.4 and §6.3): the filter on its own, then the
emulated Pioneer on a real pty whose odometry drifts 5 %, seen by the synthetic camera at
its true pose, the estimates crossing a real Zenoh bus to the robot's body."""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest

from protocol.codec import encode
from protocol.keys import Keys
from transport.zenoh_session import ZenohTransport
from robot_agent.bodies import PioneerBody
from robot_agent.camera_fixes import follow_camera
from pioneer.client import ArcosClient
from pioneer.emulator import ArcosEmulator
from pioneer.fusion import PoseFusion, compose, relative
from vision_service.markers import MarkedObject, reconstruct
from vision_service.service import poses_message
from vision_service.synthetic import ROBOT_BODY, SceneObject
from vision_service.tracker import Tracker
from vision_service.trials import lab_camera, lab_classes

DRIFT = 0.05


def _drive(seconds: float, dt: float = 0.05):
    """A robot going round a 200 × 120 rectangle at 40 units/s: its true poses, and what an
    odometry that overstates distance and turn by 5 % makes of them."""
    truth, odo = [(100.0, 100.0, 0.0)], [(100.0, 100.0, 0.0)]
    t = 0.0
    while t < seconds:
        phase = t % 12.0
        v, w = (40.0, 0.0) if phase < 5.0 or 6.0 <= phase < 9.0 else (0.0, math.pi / 2)
        if phase >= 11.0:
            v, w = 0.0, math.pi / 2
        step = (v * dt, 0.0, w * dt)
        truth.append(compose(truth[-1], step))
        odo.append(compose(odo[-1], (step[0] * (1 + DRIFT), 0.0, step[2] * (1 + DRIFT))))
        t += dt
    return truth, odo, dt


def test_camera_fixes_hold_the_pose_where_odometry_drifts():
    """Odometry off by 5 % goes astray; with a fix of the true pose every 0.2 s (noise σ 0.5,
    arriving 0.1 s late) the fused pose stays within a unit (a cm) of the truth."""
    rng = np.random.default_rng(20)
    truth, odo, dt = _drive(120.0)
    fusion = PoseFusion()
    pending: list[tuple[float, tuple[float, float, float]]] = []
    for i, (p, o) in enumerate(zip(truth, odo)):
        t = i * dt
        fusion.odometry(o, t)
        if i % 4 == 0:  # a frame taken now...
            pending.append((t, (p[0] + rng.normal(0, 0.5), p[1] + rng.normal(0, 0.5), p[2] + rng.normal(0, 0.01))))
        while pending and pending[0][0] <= t - 0.1:  # ...arrives 0.1 s later
            ft, seen = pending.pop(0)
            fusion.fix(seen, ft)
    fused = fusion.pose()
    assert math.dist(odo[-1][:2], truth[-1][:2]) > 20.0  # drift alone
    assert math.dist(fused[:2], truth[-1][:2]) < 1.0
    assert fusion.fixes > 500 and fusion.refused == 0


def test_a_late_fix_is_compared_with_where_the_robot_was_when_the_frame_was_taken():
    """A fix of the true pose at t, arriving 0.3 s later while the robot drives on at 50
    units/s with exact odometry, changes nothing; taken as of its arrival it would pull the
    robot back 15 units."""
    fusion = PoseFusion()
    fusion.seed((25.0, 25.0, 0.01))
    for i in range(21):
        fusion.odometry((i * 2.5, 0.0, 0.0), i * 0.05)  # 50 units/s
    before = fusion.pose()
    assert fusion.fix((20 * 2.5 - 15.0, 0.0, 0.0), 0.7)  # where it was 0.3 s ago
    assert math.dist(fusion.pose()[:2], before[:2]) < 1e-6


def test_a_fix_far_from_the_estimate_is_refused():
    """Another robot's marker, or a false blob, 100 units off: refused, the pose kept."""
    fusion = PoseFusion()
    fusion.odometry((0.0, 0.0, 0.0), 0.0)
    fusion.odometry((1.0, 0.0, 0.0), 0.1)
    assert not fusion.fix((101.0, 0.0, 0.0), 0.1)
    assert fusion.pose() == (1.0, 0.0, 0.0) and fusion.refused == 1


def test_without_fixes_the_pose_is_odometry():
    """No camera, or it lost the robot: odometry's increments alone, from where it started."""
    fusion = PoseFusion()
    _, odo, dt = _drive(20.0)
    for i, o in enumerate(odo):
        fusion.odometry(o, i * dt)
    assert relative(fusion.pose(), odo[-1]) == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)
    assert fusion.lost(len(odo) * dt)


class Overhead:
    """The synthetic overhead camera looking at the emulator's true pose, 10 frames a second,
    its estimates published as the vision agent publishes them, stamped when taken."""

    def __init__(self, emu: ArcosEmulator, origin: tuple[float, float, float], transport: ZenohTransport,
                 keys: Keys) -> None:
        self.emu, self.origin, self.transport, self.keys = emu, origin, transport, keys
        self.marker = MarkedObject("robot/0", "olive", "jade", 30.0)
        self.camera = lab_camera()
        self.tracker = Tracker(lab_classes(self.camera, [self.marker, MarkedObject("box", "coral", "amber", 50.0)]))
        self.rng = np.random.default_rng(9)
        self.frames = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def truth(self) -> tuple[float, float, float]:
        return compose(self.origin, (self.emu.x / 10.0, self.emu.y / 10.0, self.emu.theta))

    def _run(self) -> None:
        while not self._stop.wait(0.1):
            taken, pose = time.time(), self.truth()
            frame = self.camera.render([SceneObject(self.marker, pose, ROBOT_BODY)], rng=self.rng)
            estimates = reconstruct(self.tracker.detect(frame), [self.marker], self.camera.floor)
            self.transport.publish(self.keys.vision_poses, encode(poses_message(estimates, self.frames, stamp=taken)))
            self.frames += 1

    def close(self) -> None:
        self._stop.set()
        self._thread.join(5)


def _pushing_with_the_camera(pushes: int) -> tuple[list[float], list[float], int]:
    """(fused errors, odometry errors) in world units (cm) as each of ``pushes`` pushes round a
    box ends, and the camera's fixes taken: a count of pushes, not of seconds, so that a loaded
    machine makes the same moves, only slower."""
    origin, box = (395.0, 350.0, 0.0), (475.0, 350.0, 0.0)
    keys = Keys("fusion")
    hub = ZenohTransport.open("router", listen=["tcp/127.0.0.1:0"], admin=True)
    endpoint = next(loc for loc in hub.router_locators() if loc.startswith("tcp/"))
    robot_bus = ZenohTransport.open("client", connect=[endpoint])
    emu = ArcosEmulator("p3dx", odometry_drift=DRIFT)
    client = ArcosClient(emu.port)
    camera = None
    try:
        client.connect()
        client.enable()
        body = PioneerBody(client, mm_per_unit=10.0, origin=origin)
        sub = follow_camera(robot_bus, keys, 0, body)
        assert sub is not None
        camera = Overhead(emu, origin, hub, keys)
        fused: list[float] = []
        odometry: list[float] = []
        for k in range(pushes):
            body.carry_out(k % 6, box)
            truth = camera.truth()
            fused.append(math.dist(body.pose()[:2], truth[:2]))
            odometry.append(math.dist(body.odometry()[:2], truth[:2]))
        sub.close()
        return fused, odometry, body.fusion.fixes if body.fusion else 0
    finally:
        if camera is not None:
            camera.close()
        client.close()
        emu.close()
        robot_bus.close()
        hub.close()


@pytest.mark.long
@pytest.mark.timeout(240)
def test_a_pushing_pioneer_keeps_its_pose_to_2_cm_with_the_camera_against_5_percent_drift():
    """Issue #20's goal, over 12 pushes round a box (about a minute; the slow test makes 60):
    the fused pose within 2 cm of the truth as every push ends, where the drift alone goes
    well past it."""
    fused, odometry, fixes = _pushing_with_the_camera(12)
    assert fixes > 100
    assert max(odometry) > 5.0  # 5 % drift over the pushes
    assert max(fused) <= 2.0


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_five_minutes_of_pushing_with_the_camera_stays_within_2_cm():
    """Issue #20's goal over 60 pushes, about five minutes."""
    fused, odometry, _ = _pushing_with_the_camera(60)
    assert max(odometry) > 5.0 and max(fused) <= 2.0
