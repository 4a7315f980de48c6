"""Hostile MAVLink input: random datagrams and well-formed MAVLink 2 packets.

A well-formed packet has a valid header, CRC (the message's CRC_EXTRA) and a message id the
receiver's dialect knows, and a payload of random values: floats drawn from NaN, +-inf,
+-1e30, the float32 extremes, zeros, denormals and ordinary numbers, integers over their whole
range, random bytes for strings; a quarter of them truncated (MAVLink 2 drops trailing zero
bytes; docs/mavlink.md). Half of them (by default) come from the vehicle's (or client's) own
sysid and compid, and half of those that address a target (``target_system``,
``target_component``) are addressed to the receiver, so that a receiver that checks where a
packet comes from, or whom it is for, still has to act on it.
"""

from __future__ import annotations

import random
import re
import struct
from types import ModuleType

from pymavlink.generator.mavcrc import x25crc

MAGIC_V2 = 0xFD
SPECIAL_FLOATS = (float("nan"), float("inf"), float("-inf"), 1e30, -1e30, 3.4e38, -3.4e38,
                  0.0, -0.0, 1e-45, 1e-38)
_FIELD = re.compile(r"(\d*)([a-zA-Z?])")


def _slots(fmt: str) -> list[tuple[str, int]]:
    """The struct format's items: (code, count), strings as ("s", length)."""
    return [(code, int(n or 1)) for n, code in _FIELD.findall(fmt.lstrip("<>=!@"))]


class PacketMaker:
    """Random datagrams and MAVLink 2 packets from one seeded :class:`random.Random`.

    ``dialect`` is the receiver's pymavlink dialect module; ``own`` the (sysid, compid) a
    receiver trusts, used for a share ``own_share`` of the packets (the others come from other
    systems); ``target`` the receiver's own ids.
    """

    def __init__(self, rng: random.Random, dialect: ModuleType, own: tuple[int, int],
                 target: tuple[int, int], own_share: float = 0.5) -> None:
        self.rng = rng
        self.own = own
        self.target = target
        self.own_share = own_share
        self._messages = sorted(dialect.mavlink_map.items())
        self._seq = 0

    def datagram(self) -> bytes:
        """Random bytes, a third of them starting like a MAVLink 1 or 2 packet."""
        rng = self.rng
        data = bytearray(rng.randbytes(rng.randrange(0, 300)))
        if data and rng.random() < 1 / 3:
            data[0] = rng.choice((MAGIC_V2, 0xFE))
        return bytes(data)

    def packet(self) -> tuple[int, bytes]:
        """A well-formed MAVLink 2 packet: (message id, bytes)."""
        rng = self.rng
        msg_id, cls = rng.choice(self._messages)
        aimed = rng.random() < 0.5
        payload = b"".join(
            self._value(code, n, field if aimed else "")
            for field, (code, n) in zip(cls.ordered_fieldnames, _slots(cls.unpacker.format),
                                       strict=True))
        if rng.random() < 0.25:
            payload = payload[:rng.randrange(1, len(payload) + 1)]
        sysid, compid = self.own if rng.random() < self.own_share else (
            (self.own[0] + rng.randrange(1, 256)) % 256, rng.randrange(256))  # another system
        self._seq = (self._seq + 1) & 0xFF
        header = struct.pack("<BBBBBBBHB", MAGIC_V2, len(payload), 0, 0, self._seq, sysid,
                             compid, msg_id & 0xFFFF, msg_id >> 16)
        crc = x25crc(header[1:] + payload)
        crc.accumulate(bytes([cls.crc_extra]))
        return msg_id, header + payload + struct.pack("<H", crc.crc)

    def _value(self, code: str, n: int, field: str) -> bytes:
        rng = self.rng
        if field in ("target_system", "target_component") and code == "B" and n == 1:
            return bytes([self.target[field == "target_component"]])
        if code in "sc":
            return rng.randbytes(n)
        if code in "fd":
            return struct.pack(f"<{n}{code}", *(self._float() for _ in range(n)))
        return rng.randbytes(struct.calcsize(f"<{n}{code}"))

    def _float(self) -> float:
        rng = self.rng
        if rng.random() < 0.6:
            return rng.choice(SPECIAL_FLOATS)
        return rng.gauss(0.0, 10.0 ** rng.randrange(-3, 8))
