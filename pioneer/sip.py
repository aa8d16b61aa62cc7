"""The standard SIP (server information packet, arcos.md §4: type 0x32 stopped, 0x33
moving, any 0x30–0x3F standard) and odometry from its wrapping counters, with the
conversion factors of each model (§4 table; the -sh ARCOS controllers)."""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field

__all__ = ["Sip", "decode_sip", "encode_sip", "Model", "MODELS", "Odometry", "FLAG_MOTORS", "FLAG_ESTOP"]

FLAG_MOTORS = 1 << 0
FLAG_SONAR = 0b11110  # bits 1–4: sonar arrays on
FLAG_ESTOP = 1 << 5
_HEAD = struct.Struct("<BHHhhhBHhHBB")  # type … sonar count, from payload[0]


@dataclass(frozen=True)
class Model:
    name: str
    dist_conv: float  # mm per unit
    angle_conv: float  # rad per unit
    vel_conv: float
    range_conv: float
    diff_conv: float  # ω = (vR − vL)/2 × diff_conv, so the track is 2/diff_conv mm
    max_velocity: float  # mm/s
    max_rvelocity: float  # °/s


MODELS = {
    "p3dx": Model("p3dx-sh", 1.0, 2 * math.pi / 4096, 1.0, 1.0, 0.0056, 2200.0, 500.0),
    "p3at": Model("p3at-sh", 1.0, 2 * math.pi / 4096, 1.0, 1.0, 0.0034, 1200.0, 300.0),
}


@dataclass(frozen=True)
class Sip:
    type: int
    xpos: int  # raw counters (15 bits used)
    ypos: int
    thpos: int
    lvel: int
    rvel: int
    battery: int  # 0.1 V
    stall_bumpers: int
    control: int
    flags: int
    compass: int
    sonar: tuple[tuple[int, int], ...] = ()  # (index, raw range) read this cycle

    @property
    def moving(self) -> bool:
        return self.type == 0x33

    @property
    def motors_enabled(self) -> bool:
        return bool(self.flags & FLAG_MOTORS)

    @property
    def estop(self) -> bool:
        return bool(self.flags & FLAG_ESTOP)

    @property
    def left_stall(self) -> bool:
        return bool(self.stall_bumpers & 1)

    @property
    def right_stall(self) -> bool:
        return bool(self.stall_bumpers & (1 << 8))

    @property
    def bumpers(self) -> tuple[int, int]:
        """(front, rear) bumper bits."""
        return (self.stall_bumpers >> 9) & 0x7F, (self.stall_bumpers >> 1) & 0x7F


def decode_sip(payload: bytes) -> Sip:
    """A standard SIP from its payload (type byte first); length-tolerant past the sonar block."""
    if not payload or not 0x30 <= payload[0] <= 0x3F:
        raise ValueError(f"not a standard SIP (type {payload[0] if payload else None!r})")
    if len(payload) < _HEAD.size:
        raise ValueError(f"SIP of {len(payload)} bytes is shorter than its {_HEAD.size}-byte head")
    (typ, x, y, th, lv, rv, batt, sb, ctl, flags, compass, count) = _HEAD.unpack_from(payload)
    sonar = []
    off = _HEAD.size
    for _ in range(count):
        if off + 3 > len(payload):
            raise ValueError("SIP: sonar block truncated")
        idx, rng = struct.unpack_from("<BH", payload, off)
        sonar.append((idx, rng))
        off += 3
    return Sip(typ, x, y, th, lv, rv, batt, sb, ctl, flags, compass, tuple(sonar))


def encode_sip(sip: Sip) -> bytes:
    """The payload of a standard SIP (the emulator's side)."""
    out = _HEAD.pack(sip.type, sip.xpos & 0xFFFF, sip.ypos & 0xFFFF, sip.thpos, sip.lvel, sip.rvel, sip.battery,
                     sip.stall_bumpers, sip.control, sip.flags, sip.compass, len(sip.sonar))
    for idx, rng in sip.sonar:
        out += struct.pack("<BH", idx, rng)
    return out + bytes(5) + struct.pack("<HB", sip.battery, 0)  # grip/io bytes, BATTERYX10 (0.1 V), CHARGESTATE


@dataclass
class Odometry:
    """Pose (mm, mm, rad) accumulated from the SIP counters: the position counters wrap at
    15 bits (ARIA: raw & 0x7FFF, deltas beyond ±0x1000 taken round the wrap)."""

    model: Model
    x: float = 0.0
    y: float = 0.0
    theta: float = 0.0
    _last: tuple[int, int] | None = field(default=None, repr=False)
    sonar: dict[int, float] = field(default_factory=dict)  # index → mm, merged across SIPs

    def update(self, sip: Sip) -> tuple[float, float, float]:
        raw = (sip.xpos & 0x7FFF, sip.ypos & 0x7FFF)
        if self._last is not None:
            self.x += _wrap_delta(raw[0] - self._last[0]) * self.model.dist_conv
            self.y += _wrap_delta(raw[1] - self._last[1]) * self.model.dist_conv
        else:
            self.x, self.y = raw[0] * self.model.dist_conv, raw[1] * self.model.dist_conv
        self._last = raw
        self.theta = math.atan2(math.sin(sip.thpos * self.model.angle_conv), math.cos(sip.thpos * self.model.angle_conv))
        for idx, rng in sip.sonar:
            self.sonar[idx] = rng * self.model.range_conv
        return self.x, self.y, self.theta


def _wrap_delta(d: int) -> int:
    if d > 0x1000:
        d -= 0x8000
    elif d < -0x1000:
        d += 0x8000
    return d
