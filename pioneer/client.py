"""An ARCOS client over pyserial (arcos.md §2, §6): the SYNC0/1/2 handshake with stale-
session recovery and baud fallback, OPEN, motors and sonar enabled and checked in the SIP
flags, a reader thread that keeps the latest SIP and the odometry, a PULSE keep-alive,
and safety the firmware does not give: an application-level command timeout (the robot
stops when the agent stops commanding, although pulses keep the firmware watchdog
quiet), a stop on close, at interpreter exit and when the serial link is lost."""

from __future__ import annotations

import atexit
import threading
import time
from typing import Callable

import serial

from pioneer.packets import Cmd, PacketReader, packet
from pioneer.sip import MODELS, Odometry, Sip, decode_sip

__all__ = ["ArcosClient", "ArcosError", "BAUDS"]

BAUDS = (9600, 38400, 19200, 115200, 57600)  # tried in turn when nothing answers (§6.5)


class ArcosError(RuntimeError):
    """The robot did not connect, or refused (motors off, E-stop)."""


class ArcosClient:
    def __init__(self, port: str, model: str = "p3dx", *, baud: int = 9600, reply_timeout: float = 1.0,
                 command_timeout: float = 0.5, pulse_every: float = 0.5, link_timeout: float = 2.0,
                 on_link_lost: Callable[[], None] | None = None) -> None:
        if model not in MODELS:
            raise ValueError(f"model: {model!r} is not one of {sorted(MODELS)}")
        self.port_name, self.model_name, self.model = port, model, MODELS[model]
        self.baud, self.reply_timeout = baud, reply_timeout
        self.command_timeout, self.pulse_every, self.link_timeout = command_timeout, pulse_every, link_timeout
        self.on_link_lost = on_link_lost
        self.serial: serial.Serial | None = None
        self.identity: tuple[str, str, str] = ("", "", "")
        self.sip: Sip | None = None
        self.odometry = Odometry(self.model)
        self.link_lost = False
        self.stale_sessions = 0
        self.command_timeouts = 0
        self._reader = PacketReader()
        self._lock = threading.Lock()
        self._sips = threading.Condition()
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self._last_sent = self._last_command = self._last_sip = time.monotonic()
        self._moving_commanded = False

    # -- connection --------------------------------------------------------------------
    def connect(self, attempts: int = 6) -> tuple[str, str, str]:
        """Handshake and OPEN; returns (name, class, subclass) from the SYNC2 reply."""
        bauds = [self.baud] + [b for b in BAUDS if b != self.baud]
        for attempt in range(attempts):
            baud = bauds[(attempt // 2) % len(bauds)]  # two tries at a baud, then the next
            self._open(baud)
            try:
                self.identity = self._sync()
            except TimeoutError:
                continue
            self._write(packet(Cmd.OPEN))
            self._start_threads()
            return self.identity
        self._close_port()
        raise ArcosError(f"{self.port_name}: no ARCOS robot answered after {attempts} attempts "
                         f"(bauds {', '.join(map(str, bauds[:max(1, attempts // 2)]))})")

    def _open(self, baud: int) -> None:
        if self.serial is None:
            self.serial = serial.Serial(self.port_name, baud, timeout=0.05, bytesize=8, parity="N", stopbits=1)
        else:
            self.serial.baudrate = baud
        self.serial.reset_input_buffer()
        self._reader = PacketReader()

    def _read_packet(self, timeout: float) -> bytes | None:
        assert self.serial is not None
        deadline = time.monotonic() + timeout
        pending: list[bytes] = []
        while time.monotonic() < deadline:
            pending.extend(self._reader.feed(self.serial.read(256)))
            if pending:
                return pending[0]
        return None

    def _sync(self) -> tuple[str, str, str]:
        for _ in range(4):
            self._write(packet(Cmd.SYNC0))
            reply = self._read_packet(self.reply_timeout)
            if reply is None:
                raise TimeoutError
            if 0x30 <= reply[0] <= 0x3F:  # a SIP: the last session is still open (§2.3)
                self.stale_sessions += 1
                self._write(packet(Cmd.CLOSE))
                time.sleep(0.4)
                assert self.serial is not None
                self.serial.reset_input_buffer()
                self._reader = PacketReader()
                continue
            if reply[0] != 0:
                continue
            self._write(packet(Cmd.SYNC1))
            reply = self._read_packet(self.reply_timeout)
            if reply is None or reply[0] != 1:
                continue
            self._write(packet(Cmd.SYNC2))
            reply = self._read_packet(self.reply_timeout)
            if reply is None or reply[0] != 2:
                continue
            parts = reply[1:].split(b"\0")
            return tuple(p.decode(errors="replace") for p in (parts + [b"", b"", b""])[:3])  # type: ignore[return-value]
        raise TimeoutError

    def _start_threads(self) -> None:
        self._stop.clear()
        self._last_sip = time.monotonic()
        for target, name in ((self._read_loop, "arcos-reader"), (self._safety_loop, "arcos-safety")):
            t = threading.Thread(target=target, name=name, daemon=True)
            t.start()
            self._threads.append(t)
        atexit.register(self.close)

    # -- running -----------------------------------------------------------------------
    def _write(self, data: bytes) -> None:
        with self._lock:
            if self.serial is None:
                raise ArcosError("not connected")
            self.serial.write(data)
            self._last_sent = time.monotonic()

    def _read_loop(self) -> None:
        while not self._stop.is_set():
            try:
                assert self.serial is not None
                data = self.serial.read(512)
            except (serial.SerialException, OSError, AssertionError, TypeError):
                self._lost()
                return
            for payload in self._reader.feed(data):
                if 0x30 <= payload[0] <= 0x3F:
                    try:
                        sip = decode_sip(payload)
                    except ValueError:
                        continue
                    with self._sips:
                        self.sip = sip
                        self.odometry.update(sip)
                        self._last_sip = time.monotonic()
                        self._sips.notify_all()

    def _safety_loop(self) -> None:
        while not self._stop.wait(0.05):
            now = time.monotonic()
            try:
                if self._moving_commanded and now - self._last_command > self.command_timeout:
                    self._moving_commanded = False  # the agent went quiet: stop, whatever the watchdog says
                    self.command_timeouts += 1
                    self._write(packet(Cmd.VEL, 0))
                    self._write(packet(Cmd.RVEL, 0))
                elif now - self._last_sent > self.pulse_every:
                    self._write(packet(Cmd.PULSE))
            except (serial.SerialException, OSError, ArcosError):
                self._lost()
                return
            if now - self._last_sip > self.link_timeout:
                self._lost()
                return

    def _lost(self) -> None:
        if not self.link_lost:
            self.link_lost = True
            self._stop.set()
            if self.on_link_lost is not None:
                self.on_link_lost()

    def wait_sip(self, predicate: Callable[[Sip], bool], timeout: float) -> Sip | None:
        """The first SIP (from now on) satisfying ``predicate``, or None after ``timeout`` s."""
        deadline = time.monotonic() + timeout
        with self._sips:
            while True:
                if self.sip is not None and predicate(self.sip):
                    return self.sip
                left = deadline - time.monotonic()
                if left <= 0 or self.link_lost:
                    return None
                self._sips.wait(left)

    def enable(self, motors: bool = True, sonar: bool = True, retries: int = 5) -> None:
        """ENABLE and SONAR, checked in the SIP flags; an E-stop or the MOTORS button is reported."""
        for _ in range(retries):
            self._write(packet(Cmd.ENABLE, 1 if motors else 0))
            self._write(packet(Cmd.SONAR, 1 if sonar else 0))
            sip = self.wait_sip(lambda s: s.motors_enabled == motors, 1.0)
            if sip is not None:
                return
        if self.sip is not None and self.sip.estop:
            raise ArcosError(f"{self.port_name}: E-stop pressed; release it, then enable the motors")
        raise ArcosError(f"{self.port_name}: the motors did not enable (MOTORS button off, or a stall?)")

    def set_velocity(self, v_mm_s: float, w_deg_s: float) -> None:
        """VEL and RVEL, within the model's limits; must be repeated within ``command_timeout``."""
        v = int(round(max(-self.model.max_velocity, min(self.model.max_velocity, v_mm_s))))
        w = int(round(max(-self.model.max_rvelocity, min(self.model.max_rvelocity, w_deg_s))))
        self._last_command = time.monotonic()
        self._moving_commanded = bool(v or w)
        self._write(packet(Cmd.VEL, v))
        self._write(packet(Cmd.RVEL, w))

    def set_wheels(self, left_mm_s: float, right_mm_s: float) -> None:
        """VEL2 (§3): each wheel in Vel2Divisor (20 mm/s) units, left in the high byte."""
        left = max(-128, min(127, int(round(left_mm_s / 20.0))))
        right = max(-128, min(127, int(round(right_mm_s / 20.0))))
        raw = ((left & 0xFF) << 8) | (right & 0xFF)
        self._last_command = time.monotonic()
        self._moving_commanded = bool(left or right)
        self._write(packet(Cmd.VEL2, raw - 0x10000 if raw & 0x8000 else raw))

    def set_limits(self, max_v_mm_s: int | None = None, max_w_deg_s: int | None = None,
                   accel_mm_s2: int | None = None) -> None:
        """SETV, SETRV and SETA: the firmware's caps on VEL and RVEL, and its acceleration."""
        for cmd, value in ((Cmd.SETV, max_v_mm_s), (Cmd.SETRV, max_w_deg_s), (Cmd.SETA, accel_mm_s2)):
            if value is not None:
                self._write(packet(cmd, int(value)))

    def stop(self) -> None:
        self._moving_commanded = False
        self._write(packet(Cmd.STOP))

    def estop(self) -> None:
        self._moving_commanded = False
        self._write(packet(Cmd.ESTOP))

    def pose(self) -> tuple[float, float, float]:
        """Odometry: mm, mm, rad."""
        with self._sips:
            return self.odometry.x, self.odometry.y, self.odometry.theta

    def _close_port(self) -> None:
        if self.serial is not None:
            try:
                self.serial.close()
            finally:
                self.serial = None

    def close(self) -> None:
        """STOP, motors off, CLOSE (§2.7), then the port; safe to call twice."""
        if self.serial is None:
            return
        try:
            if not self.link_lost:
                self._write(packet(Cmd.STOP))
                self._write(packet(Cmd.ENABLE, 0))
                self._write(packet(Cmd.CLOSE))
        except (serial.SerialException, OSError, ArcosError):
            pass
        self._stop.set()
        for t in self._threads:
            if t is not threading.current_thread():
                t.join(timeout=2)
        self._threads.clear()
        self._close_port()
        atexit.unregister(self.close)
