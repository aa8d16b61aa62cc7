"""A protocol-faithful ARCOS robot emulator on a pseudo-terminal (arcos.md §2, §6.10).

The sync state machine 0 → 1 → 2 (SYNC0 and SYNC1 echoed, SYNC2 answered with name,
class and subclass; an out-of-order packet restarts it at 0, as real ARCOS does); OPEN
starts a standard SIP every ``sip_cycle`` seconds; ENABLE, SONAR, SETV/SETRV caps, VEL,
RVEL, VEL2, STOP, ESTOP, SETO, CONFIG, CLOSE; the firmware watchdog stops the robot when
no packet has come for ``watchdog`` seconds. The body moves as a unicycle; ``x``, ``y``,
``theta`` are where it truly is, and the SIP reports odometry, which with ``odometry_drift``
(say 0.05) overstates every distance and turn by that fraction, as a worn or slipping
wheel does (SETO resets odometry, not the robot). A client that
vanishes without CLOSE leaves the session open: the next SYNC0 meets a SIP (the stale
session a client must recover from).
"""

from __future__ import annotations

import math
import os
import select
import threading
import time
import tty

from pioneer.packets import ARGINT, ARGNINT, Cmd, PacketReader, checksum
from pioneer.sip import FLAG_ESTOP, FLAG_MOTORS, FLAG_SONAR, MODELS, Sip, encode_sip

__all__ = ["ArcosEmulator"]


def _frame(payload: bytes) -> bytes:
    c = checksum(payload)
    return b"\xfa\xfb" + bytes([len(payload) + 2]) + payload + bytes([c >> 8, c & 0xFF])


def _int_arg(payload: bytes) -> int | None:
    if len(payload) >= 4 and payload[1] in (ARGINT, ARGNINT):
        v = payload[2] | (payload[3] << 8)
        return -v if payload[1] == ARGNINT else v
    return None


class ArcosEmulator:
    def __init__(self, model: str = "p3dx", *, sip_cycle: float = 0.1, watchdog: float = 2.0,
                 name: str = "sqkf-emulator", pose: tuple[float, float, float] = (0.0, 0.0, 0.0),
                 odometry_drift: float = 0.0) -> None:
        if model not in MODELS:
            raise ValueError(f"model: {model!r} is not one of {sorted(MODELS)}")
        self.model = MODELS[model]
        self.subclass = self.model.name
        self.name, self.sip_cycle, self.watchdog = name, sip_cycle, watchdog
        self.x, self.y, self.theta = pose  # mm, mm, rad: the truth
        self.drift = odometry_drift
        self.odometry = list(pose)  # what the SIP reports
        self.v = 0.0  # mm/s, as commanded (after caps)
        self.w = 0.0  # °/s
        self.max_v, self.max_w = 750.0, 100.0  # SETV / SETRV defaults of the firmware
        self.motors = False
        self.sonar_on = False
        self.estopped = False
        self.sync = 0
        self.opened = False
        self.last_packet = time.monotonic()
        self.watchdog_stops = 0
        self.packets: list[int] = []  # command numbers received, for tests
        self._reader = PacketReader()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._master, slave = os.openpty()
        tty.setraw(self._master)
        self.port = os.ttyname(slave)
        self._slave = slave  # kept open so the pty survives clients coming and going
        self._thread = threading.Thread(target=self._run, name="arcos-emulator", daemon=True)
        self._thread.start()

    # -- I/O ---------------------------------------------------------------------------
    def _send(self, payload: bytes) -> None:
        try:
            os.write(self._master, _frame(payload))
        except OSError:
            pass

    def _run(self) -> None:
        last_sip = last_step = time.monotonic()
        while not self._stop.is_set():
            ready, _, _ = select.select([self._master], [], [], 0.01)
            if ready:
                try:
                    data = os.read(self._master, 4096)
                except OSError:
                    data = b""
                for payload in self._reader.feed(data):
                    self._handle(payload)
            now = time.monotonic()
            with self._lock:
                self._integrate(now - last_step)
                last_step = now
                if self.opened and now - self.last_packet > self.watchdog and (self.v or self.w):
                    self.v = self.w = 0.0  # the firmware watchdog: no client packet for too long
                    self.watchdog_stops += 1
            if self.opened and now - last_sip >= self.sip_cycle:
                last_sip = now
                self._send(encode_sip(self.sip()))

    def _integrate(self, dt: float) -> None:
        w = math.radians(self.w)
        self.x, self.y, self.theta = _unicycle((self.x, self.y, self.theta), self.v, w, dt)
        self.odometry = list(_unicycle(tuple(self.odometry), self.v * (1 + self.drift), w * (1 + self.drift), dt))

    def sip(self) -> Sip:
        with self._lock:
            m = self.model
            half_track = 1.0 / m.diff_conv  # mm: ω = (vR − vL)/2 × DiffConv
            w = math.radians(self.w)
            left, right = self.v - w * half_track, self.v + w * half_track
            flags = (FLAG_MOTORS if self.motors else 0) | (FLAG_SONAR if self.sonar_on else 0) | \
                (FLAG_ESTOP if self.estopped else 0)
            moving = bool(self.v or self.w)
            ox, oy, oth = self.odometry
            return Sip(0x33 if moving else 0x32, int(round(ox / m.dist_conv)) & 0x7FFF,
                       int(round(oy / m.dist_conv)) & 0x7FFF, int(round(oth / m.angle_conv)),
                       int(round(left / m.vel_conv)), int(round(right / m.vel_conv)), 121, 0, 0, flags, 0, ())

    # -- protocol ----------------------------------------------------------------------
    def _handle(self, payload: bytes) -> None:
        cmd = payload[0]
        with self._lock:
            self.last_packet = time.monotonic()
            self.packets.append(cmd)
        if not self.opened:
            self._handshake(cmd)
            return
        arg = _int_arg(payload)
        with self._lock:
            if cmd == Cmd.CLOSE:
                self.opened, self.sync, self.v, self.w, self.motors = False, 0, 0.0, 0.0, False
            elif cmd == Cmd.ENABLE and arg is not None:
                self.motors = bool(arg) and not self.estopped
            elif cmd == Cmd.SONAR and arg is not None:
                self.sonar_on = bool(arg)
            elif cmd == Cmd.SETV and arg is not None:
                self.max_v = float(abs(arg))
            elif cmd == Cmd.SETRV and arg is not None:
                self.max_w = float(abs(arg))
            elif cmd == Cmd.VEL and arg is not None:
                self.v = self._capped(arg, self.max_v) if self.motors else 0.0
            elif cmd == Cmd.RVEL and arg is not None:
                self.w = self._capped(arg, self.max_w) if self.motors else 0.0
            elif cmd == Cmd.VEL2 and arg is not None:
                raw = arg & 0xFFFF
                left, right = _int8(raw >> 8) * 20.0, _int8(raw & 0xFF) * 20.0  # Vel2Divisor
                v, w = (left + right) / 2, math.degrees((right - left) / 2 * self.model.diff_conv)
                self.v = self._capped(v, self.max_v) if self.motors else 0.0
                self.w = self._capped(w, self.max_w) if self.motors else 0.0
            elif cmd == Cmd.STOP:
                self.v = self.w = 0.0
            elif cmd == Cmd.ESTOP:
                self.v = self.w = 0.0
                self.estopped, self.motors = True, False
            elif cmd == Cmd.SETO:
                self.odometry = [0.0, 0.0, 0.0]
        if cmd == Cmd.CONFIG:
            self._send(bytes([0x20]) + b"Pioneer\0" + self.subclass.encode() + b"\0" + b"EMU\0")

    def _capped(self, value: float, cap: float) -> float:
        return max(-cap, min(cap, float(value))) if not self.estopped else 0.0

    def _handshake(self, cmd: int) -> None:
        if self.sync == 0 and cmd == Cmd.SYNC0:
            self.sync = 1
            self._send(bytes([0]))
        elif self.sync == 1 and cmd == Cmd.SYNC1:
            self.sync = 2
            self._send(bytes([1]))
        elif self.sync == 2 and cmd == Cmd.SYNC2:
            self.sync = 3
            self._send(bytes([2]) + self.name.encode() + b"\0Pioneer\0" + self.subclass.encode() + b"\0")
        elif self.sync == 3 and cmd == Cmd.OPEN:
            self.opened = True
        else:
            self.sync = 0  # out of order: start again from SYNC0

    def estop_released(self) -> None:
        """The E-stop button released (the motors still need ENABLE 1)."""
        with self._lock:
            self.estopped = False

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2)
        for fd in (self._master, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass


def _unicycle(pose: tuple[float, float, float], v: float, w: float, dt: float) -> tuple[float, float, float]:
    x, y, th = pose
    if abs(w) < 1e-9:
        return x + v * dt * math.cos(th), y + v * dt * math.sin(th), th
    th2 = th + w * dt
    return (x + v / w * (math.sin(th2) - math.sin(th)), y - v / w * (math.cos(th2) - math.cos(th)),
            math.atan2(math.sin(th2), math.cos(th2)))


def _int8(b: int) -> int:
    return b - 256 if b & 0x80 else b
