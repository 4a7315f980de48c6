"""The parameters a persona exposes over the MAVLink parameter protocol.

Only the parameters clients actually ask for are here (MAVSDK reads ``MIS_TAKEOFF_ALT``; QGC and
MAVProxy list everything), each with its flight stack's name, type and the value this simulator
really uses. A parameter is writable only where the simulator honours the new value; writing a
read-only one answers its unchanged value (and the persona says why in a STATUSTEXT).

Wire encoding of integer parameters (PARAM_VALUE.param_value is a float): PX4 copies the
integer's bytes into the float (MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE), ArduPilot casts
the integer to float (PARAM_ENCODE_C_CAST). MAVSDK decodes per autopilot the same way.
"""

from __future__ import annotations

import enum
import math
import struct
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass

from pymavlink.dialects.v20 import all as mavlink2


class ParamEncoding(enum.Enum):
    BYTEWISE = "bytewise"  # PX4
    C_CAST = "c_cast"  # ArduPilot


_INT_TYPES = {
    mavlink2.MAV_PARAM_TYPE_UINT8: "<B",
    mavlink2.MAV_PARAM_TYPE_INT8: "<b",
    mavlink2.MAV_PARAM_TYPE_UINT16: "<H",
    mavlink2.MAV_PARAM_TYPE_INT16: "<h",
    mavlink2.MAV_PARAM_TYPE_UINT32: "<I",
    mavlink2.MAV_PARAM_TYPE_INT32: "<i",
}
REAL32 = mavlink2.MAV_PARAM_TYPE_REAL32
INT8 = mavlink2.MAV_PARAM_TYPE_INT8
INT16 = mavlink2.MAV_PARAM_TYPE_INT16
INT32 = mavlink2.MAV_PARAM_TYPE_INT32


@dataclass
class Param:
    """One parameter; ``on_set`` (if any) makes it writable and applies a new value."""

    name: str
    value: float
    type: int = REAL32
    on_set: Callable[[float], None] | None = None

    @property
    def writable(self) -> bool:
        return self.on_set is not None


class ParamTable:
    """An ordered set of parameters with MAVLink encoding (indices follow insertion order)."""

    def __init__(self, params: Iterable[Param], encoding: ParamEncoding) -> None:
        self._params = list(params)
        self._by_name = {p.name: p for p in self._params}
        if len(self._by_name) != len(self._params):
            raise ValueError("duplicate parameter names")
        self.encoding = encoding

    def __len__(self) -> int:
        return len(self._params)

    def __iter__(self) -> Iterator[Param]:
        return iter(self._params)

    def get(self, name: str) -> Param | None:
        return self._by_name.get(name)

    def value(self, name: str) -> float:
        return self._by_name[name].value

    def find(self, name: str, index: int) -> Param | None:
        """By index when ``index >= 0`` (PARAM_REQUEST_READ convention), else by name."""
        if index >= 0:
            return self._params[index] if index < len(self._params) else None
        return self._by_name.get(name)

    def set(self, name: str, wire_value: float, wire_type: int) -> Param | None:
        """Apply a PARAM_SET; returns the parameter (changed if writable) or None if unknown."""
        p = self._by_name.get(name)
        if p is None:
            return None
        value = self.decode(wire_value, wire_type if wire_type else p.type)
        if p.on_set is not None and math.isfinite(value):
            try:
                p.on_set(value)
            except ValueError:
                return p  # out of range: unchanged (the PARAM_VALUE reply shows the old value)
            p.value = float(int(value)) if p.type in _INT_TYPES else value
        return p

    def set_value(self, name: str, value: float) -> None:
        """Set a writable parameter to ``value`` (as a parameter file does); ValueError names
        an unknown, fixed or out-of-range one."""
        p = self._by_name.get(name)
        if p is None:
            raise ValueError(f"unknown parameter {name!r}")
        if p.on_set is None:
            raise ValueError(f"parameter {name} is fixed in simbridge ({p.value:g})")
        p.on_set(value)  # ValueError when out of range
        p.value = float(round(value)) if p.type in _INT_TYPES else float(value)

    def encode(self, p: Param) -> float:
        """PARAM_VALUE.param_value for ``p`` under this table's encoding."""
        if p.type not in _INT_TYPES or self.encoding is ParamEncoding.C_CAST:
            return float(p.value)
        raw = struct.pack("<i", int(p.value)) if p.type == INT32 else _pad4(p)
        return float(struct.unpack("<f", raw)[0])

    def decode(self, wire_value: float, wire_type: int) -> float:
        """The value a PARAM_SET carries, undoing this table's integer encoding."""
        if wire_type not in _INT_TYPES or self.encoding is ParamEncoding.C_CAST:
            return float(wire_value)
        raw = struct.pack("<f", wire_value)
        fmt = _INT_TYPES[wire_type]
        size = struct.calcsize(fmt)
        return float(struct.unpack(fmt, raw[:size])[0])

    def message(self, p: Param) -> mavlink2.MAVLink_param_value_message:
        index = self._params.index(p)
        return mavlink2.MAVLink_param_value_message(
            p.name.encode("ascii"), self.encode(p), p.type, len(self._params), index
        )


def _pad4(p: Param) -> bytes:
    fmt = _INT_TYPES[p.type]
    return struct.pack(fmt, int(p.value)).ljust(4, b"\x00")
