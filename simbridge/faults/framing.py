"""Cuts a MAVLink byte stream (a TCP connection, a serial port) into whole frames without
decoding them, so that a fault stage drops, delays or corrupts packets, not arbitrary chunks.

Only the start byte and the length fields are read (docs/mavlink.md): signed, unknown and
broken packets pass as they came. Bytes before a start byte leave as one piece of their own.
"""

from __future__ import annotations

V1_START, V2_START = 0xFE, 0xFD  # mavlink.io, "Packet Format"
V1_HEADER, V2_HEADER = 6, 10  # bytes before the payload, start byte included (same page)
CRC_BYTES = 2
_V1_OVERHEAD, _V2_OVERHEAD = V1_HEADER + CRC_BYTES, V2_HEADER + CRC_BYTES
_V2_SIGNATURE = 13  # bytes appended when incompat_flags has MAVLINK_IFLAG_SIGNED (0x01)
_V2_MIN = 3  # start byte, payload length, incompat flags: enough to know the frame's size


class MavlinkFramer:
    """Feed it stream bytes; it returns the frames (and pieces of non-MAVLink bytes) complete."""

    def __init__(self) -> None:
        self._buf = bytearray()

    def feed(self, data: bytes) -> list[bytes]:
        """The whole pieces that ``data`` completes, in stream order."""
        self._buf += data
        out = []
        while self._buf:
            start = _first_start(self._buf)
            if start != 0:
                cut = len(self._buf) if start < 0 else start
                out.append(bytes(self._buf[:cut]))
                del self._buf[:cut]
                continue
            size = _frame_size(self._buf)
            if size is None or size > len(self._buf):
                break
            out.append(bytes(self._buf[:size]))
            del self._buf[:size]
        return out


def _first_start(buf: bytearray) -> int:
    found = [i for i in (buf.find(V1_START), buf.find(V2_START)) if i >= 0]
    return min(found, default=-1)


def _frame_size(buf: bytearray) -> int | None:
    """The size of the frame starting ``buf`` (None: not enough bytes to tell)."""
    if buf[0] == V1_START:
        return _V1_OVERHEAD + buf[1] if len(buf) >= 2 else None
    if len(buf) < _V2_MIN:
        return None
    return _V2_OVERHEAD + buf[1] + (_V2_SIGNATURE if buf[2] & 0x01 else 0)
