"""ARCOS packet framing (arcos.md §1): ``FA FB | N | payload | cksum_hi cksum_lo`` with
N = len(payload) + 2; payload[0] is the command or packet type; arguments are
little-endian; the checksum sums big-endian byte pairs of the payload (an odd last
byte XOR-ed into the low byte) and travels high byte first."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterator

__all__ = ["Cmd", "ARGINT", "ARGNINT", "ARGSTR", "checksum", "packet", "PacketReader", "MAX_SEND"]

HEADER = b"\xfa\xfb"
ARGINT, ARGNINT, ARGSTR = 0x3B, 0x1B, 0x2B
MAX_SEND = 200  # build client packets of at most 200 bytes (§1, maximum size)


class Cmd:
    """Command numbers (§3)."""

    PULSE, SYNC0 = 0, 0
    OPEN, SYNC1 = 1, 1
    CLOSE, SYNC2 = 2, 2
    ENABLE, SETA, SETV, SETO, MOVE, ROTATE, SETRV, VEL, HEAD, DHEAD = 4, 5, 6, 7, 8, 9, 10, 11, 12, 13
    SAY, CONFIG, ENCODER, RVEL, SETRA, SONAR, STOP, VEL2, HOSTBAUD, ESTOP = 15, 18, 19, 21, 23, 28, 29, 32, 50, 55


def checksum(payload: bytes) -> int:
    c = 0
    n = len(payload)
    for i in range(0, n - 1, 2):
        c = (c + ((payload[i] << 8) | payload[i + 1])) & 0xFFFF
    if n % 2:
        c ^= payload[-1]
    return c


def packet(command: int, arg: int | bytes | str | None = None) -> bytes:
    """One client packet: no argument, a signed integer (ARGINT / ARGNINT with |arg|), or a
    length-prefixed string (ARGSTR)."""
    if not 0 <= command <= 255:
        raise ValueError(f"command: {command} is not a byte")
    body = bytes([command])
    if isinstance(arg, bool):
        raise TypeError("arg: a bool is not an ARCOS argument (send 0 or 1)")
    if isinstance(arg, int):
        if not -32767 <= arg <= 32767:
            raise ValueError(f"arg: {arg} outside the ±32767 of a 2-byte ARCOS integer")
        body += bytes([ARGNINT if arg < 0 else ARGINT]) + abs(arg).to_bytes(2, "little")
    elif isinstance(arg, (bytes, str)):
        data = arg.encode("ascii") if isinstance(arg, str) else arg
        if len(data) > 199:
            raise ValueError(f"arg: a string of {len(data)} bytes; at most 199")
        body += bytes([ARGSTR, len(data)]) + data
    elif arg is not None:
        raise TypeError(f"arg: {type(arg).__name__} is not an ARCOS argument")
    c = checksum(body)
    out = HEADER + bytes([len(body) + 2]) + body + bytes([c >> 8, c & 0xFF])
    if len(out) > MAX_SEND:
        raise ValueError(f"packet of {len(out)} bytes; at most {MAX_SEND}")
    return out


@dataclass
class PacketReader:
    """Resynchronising receiver (§6.3): scan for FA FB, read N, take N bytes, verify the
    checksum; a bad packet is dropped and the scan resumes one byte after its header."""

    buffer: bytearray = field(default_factory=bytearray)
    dropped: int = 0

    def feed(self, data: bytes) -> Iterator[bytes]:
        """Add bytes; yield every complete, valid payload (type byte first)."""
        self.buffer += data
        while True:
            start = self.buffer.find(HEADER)
            if start < 0:
                del self.buffer[:max(0, len(self.buffer) - 1)]  # keep a trailing FA: a header may be split
                return
            if start:
                del self.buffer[:start]
            if len(self.buffer) < 3:
                return
            n = self.buffer[2]
            if n < 3:  # no room for a type byte and a checksum: not a packet
                self.dropped += 1
                del self.buffer[:2]
                continue
            if len(self.buffer) < 3 + n:
                return
            payload = bytes(self.buffer[3:3 + n - 2])
            want = (self.buffer[3 + n - 2] << 8) | self.buffer[3 + n - 1]
            if checksum(payload) == want:
                del self.buffer[:3 + n]
                yield payload
            else:
                self.dropped += 1
                del self.buffer[:2]  # rescan after this header
