"""ARCOS framing, checksum, receiver and odometry (docs/architecture.md §7 and its sources, §9):
every worked example of §1e, byte for byte."""

from __future__ import annotations

import math

import pytest

from pioneer.packets import Cmd, PacketReader, checksum, packet
from pioneer.sip import MODELS, Odometry, Sip, decode_sip, encode_sip

GOLDEN = [  # arcos.md §1e
    ((Cmd.SYNC0, None), "FA FB 03 00 00 00"),
    ((Cmd.SYNC1, None), "FA FB 03 01 00 01"),
    ((Cmd.SYNC2, None), "FA FB 03 02 00 02"),
    ((Cmd.STOP, None), "FA FB 03 1D 00 1D"),
    ((Cmd.ESTOP, None), "FA FB 03 37 00 37"),
    ((Cmd.SETO, None), "FA FB 03 07 00 07"),
    ((Cmd.CONFIG, None), "FA FB 03 12 00 12"),
    ((Cmd.RVEL, -20), "FA FB 06 15 1B 14 00 29 1B"),
    ((Cmd.ENABLE, 1), "FA FB 06 04 3B 01 00 05 3B"),
    ((Cmd.ENABLE, 0), "FA FB 06 04 3B 00 00 04 3B"),
    ((Cmd.SONAR, 1), "FA FB 06 1C 3B 01 00 1D 3B"),
    ((Cmd.SETA, 1000), "FA FB 06 05 3B E8 03 ED 3E"),
    ((Cmd.SETA, -1000), "FA FB 06 05 1B E8 03 ED 1E"),
    ((Cmd.VEL, 300), "FA FB 06 0B 3B 2C 01 37 3C"),
    ((Cmd.VEL, -300), "FA FB 06 0B 1B 2C 01 37 1C"),
    ((Cmd.SAY, bytes([5, 60])), "FA FB 07 0F 2B 02 05 3C 11 0C"),
]


@pytest.mark.parametrize("call, wire", GOLDEN, ids=[w for _, w in GOLDEN])
def test_every_worked_example_is_produced_exactly(call, wire):
    assert packet(*call) == bytes.fromhex(wire)


def test_vel2_packs_left_high_right_low_as_a_signed_int():
    """§3: L = −1, R = +5 (Vel2Divisor units) → FA FB 06 20 1B FB 00 1B 1B."""
    v = ((-1 & 0xFF) << 8) | (5 & 0xFF)
    signed = v - 0x10000 if v & 0x8000 else v
    assert packet(Cmd.VEL2, signed) == bytes.fromhex("FA FB 06 20 1B FB 00 1B 1B")


def test_checksum_of_an_odd_length_payload_xors_the_last_byte_into_the_low_byte():
    assert checksum(bytes([0x0F, 0x2B, 0x02, 0x05, 0x3C])) == (0x0F2B + 0x0205) ^ 0x3C == 0x110C


def test_packet_refuses_bad_arguments():
    with pytest.raises(ValueError, match="32767"):
        packet(Cmd.VEL, 40000)
    with pytest.raises(TypeError, match="bool"):
        packet(Cmd.ENABLE, True)


def test_receiver_recovers_from_garbage_truncation_and_bad_checksums():
    """§6.3: scan for FA FB, verify, drop, rescan; a packet split across reads is joined."""
    good = packet(Cmd.VEL, 300)
    bad = bytearray(packet(Cmd.RVEL, -20))
    bad[-1] ^= 0xFF
    truncated = packet(Cmd.SETA, 1000)[:5]
    stream = b"\x00\x13\xfa" + bytes(bad) + truncated + good + b"\xfa\xfb\x01" + packet(Cmd.STOP)
    reader = PacketReader()
    got = []
    for i in range(0, len(stream), 4):  # arbitrary read boundaries
        got += list(reader.feed(stream[i:i + 4]))
    assert got == [good[3:-2], packet(Cmd.STOP)[3:-2]]
    assert reader.dropped >= 2


def test_sip_round_trips_with_sonar_and_flags():
    sip = Sip(0x33, 1200, 32000, -2048, 150, 170, 121, (1 << 8) | 0b11, 0, 0b11111, 90, ((3, 812), (4, 90)))
    back = decode_sip(encode_sip(sip))
    assert back == sip and back.moving and back.motors_enabled and not back.estop
    assert back.left_stall and back.right_stall and back.bumpers == (0, 1)


def test_odometry_crosses_the_15_bit_wrap_without_a_jump():
    """§4: counters wrap at 32768; 32760 → 5 is a move of +13 units, not −32755."""
    odo = Odometry(MODELS["p3dx"])
    head = dict(thpos=1024, lvel=0, rvel=0, battery=120, stall_bumpers=0, control=0, flags=1, compass=0)
    odo.update(Sip(0x33, 32760, 100, **head))
    x, y, th = odo.update(Sip(0x33, 5 | 0x8000, 90, **head))  # the 16th bit is not used
    assert x == pytest.approx(32760 + 13) and y == pytest.approx(90)
    assert th == pytest.approx(math.pi / 2)
    odo.update(Sip(0x33, 32760, 32767, **head))
    assert odo.x == pytest.approx(32760) and odo.y == pytest.approx(90 - 91)  # back again, and y wrapped down
