"""The ARCOS client against the protocol-faithful emulator on a real pseudo-terminal
(arcos.md §2, §6): handshake, the stale-session case, motors and sonar, odometry, and the
safety the firmware does not give."""

from __future__ import annotations

import math

import pytest

from pioneer.client import ArcosClient, ArcosError
from pioneer.emulator import ArcosEmulator
from pioneer.packets import Cmd, packet
from waiting import wait_until


@pytest.fixture
def emulator():
    emu = ArcosEmulator("p3dx", name="unit-7")
    yield emu
    emu.close()


def test_handshake_opens_a_session_and_sips_stream(emulator):
    """§2: SYNC0/1/2 (the third answered with name, class, subclass), OPEN, a SIP every 100 ms."""
    client = ArcosClient(emulator.port)
    try:
        assert client.connect() == ("unit-7", "Pioneer", "p3dx-sh")
        first = client.wait_sip(lambda s: True, 2.0)
        assert first is not None and not first.motors_enabled
        client.enable()
        assert client.wait_sip(lambda s: s.motors_enabled and (s.flags & 0b11110), 2.0) is not None
    finally:
        client.close()
    assert wait_until(lambda: not emulator.opened, 5)  # CLOSE ended the session


def test_a_stale_session_is_closed_and_the_handshake_restarted(emulator):
    """§2.3: a client that vanished left the session open; SYNC0 meets a SIP; CLOSE, flush, again."""
    first = ArcosClient(emulator.port)
    first.connect()
    first.serial.close()  # gone without CLOSE
    first.serial = None
    assert wait_until(lambda: emulator.opened, 5)  # the emulator took the OPEN: a session is left open
    second = ArcosClient(emulator.port)
    try:
        assert second.connect()[0] == "unit-7" and second.stale_sessions >= 1
        assert second.wait_sip(lambda s: True, 2.0) is not None
    finally:
        second.close()
        first._stop.set()


def test_velocity_commands_move_the_robot_and_odometry_follows(emulator):
    """VEL 200 mm/s for about a second: the emulated body and the client's odometry agree."""
    client = ArcosClient(emulator.port, command_timeout=5.0)
    try:
        client.connect()
        client.enable()
        client.set_velocity(200, 0)
        assert client.wait_sip(lambda s: s.moving, 2.0) is not None
        assert wait_until(lambda: emulator.x > 150, 5)
        client.set_velocity(0, 0)
        assert client.wait_sip(lambda s: not s.moving, 2.0) is not None
        x_emu = emulator.x
        assert wait_until(lambda: abs(client.pose()[0] - x_emu) < 2.0, 3)
    finally:
        client.close()


def test_the_command_timeout_stops_the_robot_although_pulses_keep_flowing(emulator):
    """§6.7: the firmware keeps executing the last VEL while pulses arrive; our client stops it."""
    client = ArcosClient(emulator.port, command_timeout=0.4, pulse_every=0.2)
    try:
        client.connect()
        client.enable()
        client.set_velocity(300, 10)
        assert wait_until(lambda: emulator.v == 300, 2)
        assert wait_until(lambda: emulator.v == 0 and emulator.w == 0, 3)
        assert client.command_timeouts == 1 and emulator.watchdog_stops == 0  # it was us, not the firmware
    finally:
        client.close()


def test_the_firmware_watchdog_stops_a_robot_whose_client_went_silent(emulator):
    """§2.6: no client packet for 2 s and the robot stops (emulated as ARCOS does)."""
    import serial

    port = serial.Serial(emulator.port, 9600, timeout=0.2)
    try:
        for cmd in (Cmd.SYNC0, Cmd.SYNC1, Cmd.SYNC2, Cmd.OPEN):
            port.write(packet(cmd))
            wait_until(lambda c=cmd: emulator.packets[-1:] == [c], 2)
        port.write(packet(Cmd.ENABLE, 1) + packet(Cmd.VEL, 250))
        assert wait_until(lambda: emulator.v == 250, 2)
        assert wait_until(lambda: emulator.v == 0, 4) and emulator.watchdog_stops == 1
    finally:
        port.close()


def test_an_estop_is_reported_clearly_when_enabling_the_motors(emulator):
    client = ArcosClient(emulator.port)
    try:
        client.connect()
        client.estop()
        assert client.wait_sip(lambda s: s.estop, 2.0) is not None
        with pytest.raises(ArcosError, match="E-stop pressed"):
            client.enable(retries=1)
    finally:
        client.close()


def test_nothing_on_the_port_is_a_clear_error(tmp_path):
    import os
    import pty

    master, slave = pty.openpty()
    try:
        client = ArcosClient(os.ttyname(slave), reply_timeout=0.1)
        with pytest.raises(ArcosError, match="no ARCOS robot answered"):
            client.connect(attempts=2)
    finally:
        os.close(master)
        os.close(slave)


def test_vel2_sets_each_wheel(emulator):
    """§3 VEL2: high byte left, low byte right, in 20 mm/s units."""
    client = ArcosClient(emulator.port)
    try:
        client.connect()
        client.enable()
        client.set_wheels(-100, 200)  # −5 and +10 in 20 mm/s units
        assert wait_until(lambda: emulator.v == pytest.approx(50.0), 2)
        expected_w = math.degrees((200 - -100) / 2 * emulator.model.diff_conv)
        assert emulator.w == pytest.approx(expected_w)
    finally:
        client.close()


def test_a_sim_round_with_one_robots_body_on_the_emulated_pioneer(local_system, tmp_path):
    """Issue #7: robot 0 runs the same agent with `--backend pioneer` on the emulator's pty:
    it drives to each contact point on odometry and pushes; the round completes and the
    robot is stopped and its session closed at the end."""
    import json

    from world.config import WorldConfig
    from world.kinematic import World

    cfg = WorldConfig(max_steps=3)
    start = World(cfg)
    start.seed_rounds(0)
    start.reset()
    bx, by, _ = start.pose  # the round's box: put the robot's odometry origin just left of it
    config = tmp_path / "world.json"
    config.write_text(json.dumps({"max_steps": 3}))
    emu = ArcosEmulator("p3dx")
    try:
        pioneer = ["--backend", "pioneer", "--port", emu.port, "--mm-per-unit", "10",
                   "--origin", f"{bx - 80},{by},0"]
        with local_system(3, rounds=1, world_config=config, connect_session=False,
                          robot_extra={0: pioneer}) as system:
            assert system.wait_robots(180) == [0, 0, 0]
            assert len(system.events("StepEvent")) == 3
        assert Cmd.VEL in emu.packets and Cmd.RVEL in emu.packets
        assert math.hypot(emu.x, emu.y) > 20  # it drove (mm)
        assert wait_until(lambda: not emu.opened and emu.v == 0 and emu.w == 0, 5)
    finally:
        emu.close()


def test_setv_caps_what_vel_asks_for(emulator):
    """§3: VEL is capped at the SETV maximum (and RVEL at SETRV)."""
    client = ArcosClient(emulator.port, command_timeout=5.0)
    try:
        client.connect()
        client.enable()
        client.set_limits(max_v_mm_s=250, max_w_deg_s=20)
        client.set_velocity(600, 50)
        assert wait_until(lambda: emulator.v == 250 and emulator.w == 20, 2)
    finally:
        client.close()


def test_a_body_backend_is_chosen_by_name_and_a_bad_choice_is_refused_naming_it():
    """docs/architecture.md §7: the body is sim or hardware, chosen by name; the sim body stands at the contact
    point of its push facing along it (Fig 3.16), and a Pioneer without a port is refused."""
    import math

    from protocol.actions import contact_point_world, push_direction_world
    from robot_agent.bodies import SimBody, make_body

    body = make_body("sim")
    assert isinstance(body, SimBody)
    box = (400.0, 300.0, 0.3)
    x, y, theta = body.carry_out(2, box)
    dx, dy = push_direction_world(box, 2)
    assert (x, y) == contact_point_world(box, 2) and theta == math.atan2(dy, dx)
    with pytest.raises(ValueError, match="'wheels'.*known: pioneer, sim"):
        make_body("wheels")
    with pytest.raises(ValueError, match="needs --port"):
        make_body("pioneer", {})
