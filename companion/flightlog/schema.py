"""What a flight log holds: topics, JSON schemas, and the JSON form of the core's values.

A flight log is an MCAP file (``flight.mcap``) whose messages are JSON (``json`` message
encoding, ``jsonschema`` schemas); see ``companion/flightlog/README.md`` for the layout. The
encoders here are the single definition of each record, used by the writer, the reader and the
replay's comparison: a value written with :func:`ips_to_json` and read back compares equal to
the same value recomputed, bit for bit (JSON floats round-trip exactly in Python).
"""

from __future__ import annotations

import base64
import dataclasses
import json
import types
import zlib
from typing import Any, Literal, Union, get_args, get_origin, get_type_hints

import numpy as np

from companion.core.ips import IpsResult
from companion.core.params import ParamError, PilotParams
from companion.core.types import Decision, MissionState, Setpoint, Telemetry

FORMAT = "redline-flightlog"
FORMAT_VERSION = 1  # bump when a record changes meaning; readers refuse newer versions
LOG_FILE = "flight.mcap"  # frames, IPS results, decisions, parameters
TLOG_FILE = "mavlink.tlog"  # MAVLink traffic (companion run with the pymavlink driver)

TOPIC_IMAGE = "/camera/image"  # every Pilot.on_frame call: the frame (PNG) and its times
TOPIC_IPS = "/companion/ips"  # the IpsResult each on_frame returned
TOPIC_STEP = "/companion/step"  # every Pilot.step call: telemetry in, decision out
TOPIC_LOG = "/log"  # the companion's log messages during a real-time flight

META_FLIGHT = "redline.flight"  # format, versions, source, clock, start time, tlog
META_PILOT = "redline.pilot"  # params (JSON), width_px, height_px, preset
META_SETUP = "redline.setup"  # runtime or lockstep parameters (JSON)
META_TRACK = "redline.track"  # lockstep flights: the track (name, csv)
META_OUTCOME = "redline.outcome"  # written at the end of a flight: the summary (JSON)

_TIME = {
    "type": "object",
    "title": "time",
    "properties": {
        "sec": {"type": "integer", "minimum": 0},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999},
    },
}
_VEC = {"type": "array", "items": {"type": "number"}}
_VEC_OR_NULL = {"type": ["array", "null"], "items": {"type": "number"}}

# foxglove.CompressedImage (Foxglove's schema), plus the call's fields (viewers ignore them).
IMAGE_SCHEMA: dict[str, Any] = {
    "title": "foxglove.CompressedImage",
    "description": "A camera frame as the companion core saw it (PNG, RGB, lossless)",
    "type": "object",
    "properties": {
        "timestamp": _TIME | {"description": "capture time if known, else arrival time"},
        "frame_id": {"type": "string"},
        "data": {"type": "string", "contentEncoding": "base64"},
        "format": {"type": "string", "description": "png"},
        "call": {"type": "integer", "description": "index of this call among all core calls"},
        "t_s": {"type": "number", "description": "t_s passed to Pilot.on_frame"},
        "capture_s": {"type": ["number", "null"], "description": "capture time; null: unknown"},
        "arrival_s": {"type": ["number", "null"], "description": "arrival time at the companion"},
        "width": {"type": "integer"},
        "height": {"type": "integer"},
    },
}

IPS_SCHEMA: dict[str, Any] = {
    "title": "redline.IpsResult",
    "description": "What Pilot.on_frame returned for the frame of the same call (mask as CRC)",
    "type": "object",
    "properties": {
        "call": {"type": "integer"},
        "t_s": {"type": "number"},
        "error": {"type": ["string", "null"], "description": "FrameError text if rejected"},
        "flag_vtp": {"type": "boolean"},
        "vtp_rc": _VEC_OR_NULL,
        "error_px": _VEC | {"description": "(e_x, e_y) of the VTP, pixels"},
        "bearing_rad": {"type": ["number", "null"]},
        "sector": {"type": "array", "items": {"type": ["number", "null"]}},
        "flag_marker": {"type": "boolean"},
        "marker_rc": _VEC_OR_NULL,
        "marker_error_px": _VEC,
        "centre_rc": _VEC,
        "annulus_px": _VEC,
        "path_pixels": {"type": "integer"},
        "marker_pixels": {"type": "integer"},
        "marker_checked": {"type": "boolean"},
        "mask_nonzero": {"type": "integer", "description": "path pixels of the eroded mask"},
        "mask_crc32": {"type": "integer", "description": "zlib.crc32 of the (H, W) uint8 mask"},
    },
}

_SETPOINT = {
    "type": "object",
    "properties": {**{k: {"type": "number"} for k in ("north_m", "east_m", "down_m", "yaw_rad")},
                   "velocity_ned_m_s": _VEC},  # a trajectory's feed-forward; absent: none
}
STEP_SCHEMA: dict[str, Any] = {
    "title": "redline.PilotStep",
    "description": "One Pilot.step call: the telemetry it got and the decision it returned",
    "type": "object",
    "properties": {
        "call": {"type": "integer"},
        "t_s": {"type": "number"},
        "telemetry": {
            "type": "object",
            "properties": {
                "position_ned_m": _VEC,
                "velocity_ned_m_s": _VEC,
                "yaw_rad": {"type": "number"},
                "landed": {"type": "boolean"},
                "roll_rad": {"type": "number"},
                "pitch_rad": {"type": "number"},
            },
        },
        "decision": {
            "type": "object",
            "properties": {
                "state": {"type": "string", "enum": [s.name for s in MissionState]},
                "land": {"type": "boolean"},
                "setpoint": _SETPOINT,
                "reason": {"type": ["string", "null"]},
                "t_s": {"type": "number"},
            },
        },
    },
}

LOG_SCHEMA: dict[str, Any] = {
    "title": "foxglove.Log",
    "description": "A log message",
    "type": "object",
    "properties": {
        "timestamp": _TIME,
        "level": {"type": "integer", "description": "1 DEBUG, 2 INFO, 3 WARNING, 4 ERROR, 5 FATAL"},
        "message": {"type": "string"},
        "name": {"type": "string"},
        "file": {"type": "string"},
        "line": {"type": "integer", "minimum": 0},
    },
}

SCHEMAS: dict[str, dict[str, Any]] = {
    TOPIC_IMAGE: IMAGE_SCHEMA,
    TOPIC_IPS: IPS_SCHEMA,
    TOPIC_STEP: STEP_SCHEMA,
    TOPIC_LOG: LOG_SCHEMA,
}


def dumps(value: Any) -> str:
    """Compact JSON; floats as Python's shortest round-trip repr (exact)."""
    return json.dumps(value, separators=(",", ":"))


def stamp(time_ns: int) -> dict[str, int]:
    """A foxglove ``time`` from nanoseconds."""
    sec, nsec = divmod(max(0, int(time_ns)), 1_000_000_000)
    return {"sec": sec, "nsec": nsec}


def image_message(call: int, t_s: float, capture_s: float | None, arrival_s: float | None,
                  png: bytes, width: int, height: int, stamp_ns: int) -> dict[str, Any]:
    """The ``/camera/image`` message (foxglove.CompressedImage plus the call's fields)."""
    return {"timestamp": stamp(stamp_ns), "frame_id": "camera", "format": "png",
            "data": base64.b64encode(png).decode("ascii"), "call": call, "t_s": t_s,
            "capture_s": capture_s, "arrival_s": arrival_s, "width": width, "height": height}


def log_message(time_ns: int, level: int, message: str, name: str, file: str,
                line: int) -> dict[str, Any]:
    """The ``/log`` message (foxglove.Log)."""
    return {"timestamp": stamp(time_ns), "level": level, "message": message, "name": name,
            "file": file, "line": line}


def _pair(v: tuple[float, float] | None) -> list[float] | None:
    return None if v is None else [v[0], v[1]]


def ips_to_json(r: IpsResult) -> dict[str, Any]:
    """The recorded form of an :class:`IpsResult` (the mask as its pixel count and CRC)."""
    mask = np.ascontiguousarray(r.mask)
    return {
        "error": None,
        "flag_vtp": bool(r.flag_vtp),
        "vtp_rc": _pair(r.vtp_rc),
        "error_px": [r.error_px[0], r.error_px[1]],
        "bearing_rad": r.bearing_rad,
        "sector": [r.sector[0], r.sector[1]],
        "flag_marker": bool(r.flag_marker),
        "marker_rc": _pair(r.marker_rc),
        "marker_error_px": [r.marker_error_px[0], r.marker_error_px[1]],
        "centre_rc": [r.centre_rc[0], r.centre_rc[1]],
        "annulus_px": [r.annulus_px[0], r.annulus_px[1]],
        "path_pixels": int(r.path_pixels),
        "marker_pixels": int(r.marker_pixels),
        "marker_checked": bool(r.marker_checked),
        "mask_nonzero": int(np.count_nonzero(mask)),
        "mask_crc32": zlib.crc32(mask.tobytes()),
    }


def ips_error_json(message: str) -> dict[str, Any]:
    """The recorded form of an ``on_frame`` call that raised (a rejected frame)."""
    return {"error": message}


def telemetry_to_json(t: Telemetry) -> dict[str, Any]:
    return {
        "position_ned_m": [float(x) for x in t.position_ned_m],
        "velocity_ned_m_s": [float(x) for x in t.velocity_ned_m_s],
        "yaw_rad": float(t.yaw_rad),
        "landed": bool(t.landed),
        "roll_rad": float(t.roll_rad),
        "pitch_rad": float(t.pitch_rad),
    }


def telemetry_from_json(d: dict[str, Any]) -> Telemetry:
    p, v = d["position_ned_m"], d["velocity_ned_m_s"]
    return Telemetry(
        (float(p[0]), float(p[1]), float(p[2])),
        (float(v[0]), float(v[1]), float(v[2])),
        float(d["yaw_rad"]),
        bool(d["landed"]),
        float(d.get("roll_rad", 0.0)),  # logs before roll and pitch were recorded: level
        float(d.get("pitch_rad", 0.0)),
    )


def decision_to_json(d: Decision) -> dict[str, Any]:
    """Decision fields in the order a divergence is reported: state first."""
    sp = d.setpoint
    setpoint: dict[str, Any] = {"north_m": float(sp.north_m), "east_m": float(sp.east_m),
                                "down_m": float(sp.down_m), "yaw_rad": float(sp.yaw_rad)}
    if sp.velocity_ned_m_s is not None:
        setpoint["velocity_ned_m_s"] = [float(v) for v in sp.velocity_ned_m_s]
    return {
        "state": d.state.name,
        "land": bool(d.land),
        "setpoint": setpoint,
        "reason": d.reason,
        "t_s": float(d.t_s),
    }


def decision_from_json(d: dict[str, Any]) -> Decision:
    sp = d["setpoint"]
    v = sp.get("velocity_ned_m_s")
    return Decision(
        t_s=float(d["t_s"]),
        state=MissionState[d["state"]],
        setpoint=Setpoint(float(sp["north_m"]), float(sp["east_m"]), float(sp["down_m"]),
                          float(sp["yaw_rad"]),
                          None if v is None else (float(v[0]), float(v[1]), float(v[2]))),
        land=bool(d["land"]),
        reason=d["reason"],
    )


_STEP_FORMAT = (
    '{"call":%d,"t_s":%r,"telemetry":{"position_ned_m":[%r,%r,%r],"velocity_ned_m_s":[%r,%r,%r],'
    '"yaw_rad":%r,"landed":%s,"roll_rad":%r,"pitch_rad":%r},"decision":{"state":"%s","land":%s,"setpoint":{"north_m":%r,'
    '"east_m":%r,"down_m":%r,"yaw_rad":%r%s},"reason":%s,"t_s":%r}}'
)
_VELOCITY_FORMAT = ',"velocity_ned_m_s":[%r,%r,%r]'



def step_to_json(call: int, t_s: float, telemetry: Telemetry, decision: Decision) -> dict[str, Any]:
    """The ``/companion/step`` message."""
    return {"call": call, "t_s": t_s, "telemetry": telemetry_to_json(telemetry),
            "decision": decision_to_json(decision)}


def step_json_text(call: int, t_s: float, telemetry: Telemetry, decision: Decision) -> str:
    """:func:`step_to_json` as JSON text, 3x faster than json.dumps (lockstep records 200 Hz)."""
    p, v, sp = telemetry.position_ned_m, telemetry.velocity_ned_m_s, decision.setpoint
    try:
        ff = sp.velocity_ned_m_s
        velocity = "" if ff is None else _VELOCITY_FORMAT % (
            float(ff[0]), float(ff[1]), float(ff[2]))
        text = _STEP_FORMAT % (
            call, float(t_s), float(p[0]), float(p[1]), float(p[2]), float(v[0]), float(v[1]),
            float(v[2]), float(telemetry.yaw_rad), "true" if telemetry.landed else "false",
            float(telemetry.roll_rad), float(telemetry.pitch_rad),
            decision.state.name, "true" if decision.land else "false", float(sp.north_m),
            float(sp.east_m), float(sp.down_m), float(sp.yaw_rad), velocity,
            "null" if decision.reason is None else json.dumps(decision.reason),
            float(decision.t_s))
    except (TypeError, ValueError):
        text = "nan"
    if "nan" in text or "inf" in text:  # not JSON as %r spells it: let json say NaN/Infinity
        return dumps(step_to_json(call, t_s, telemetry, decision))
    return text


def normalised(value: Any) -> Any:
    """``value`` as it reads back from JSON (tuples become lists), for comparisons."""
    return json.loads(dumps(value))


# ---------------------------------------------------------------------------- parameters

def params_to_json(params: PilotParams) -> dict[str, Any]:
    """PilotParams as nested JSON objects: {"ips": {...}, "planner": {...}, "mission": {...}}."""
    return normalised(dataclasses.asdict(params))  # type: ignore[no-any-return]


def params_from_json(data: dict[str, Any]) -> PilotParams:
    """The inverse of :func:`params_to_json`; raises :class:`ParamError` on a bad value.

    Fields missing from ``data`` (a log older than this companion) take their defaults.
    """
    value = _from_json(PilotParams, data, "params")
    assert isinstance(value, PilotParams)
    return value


def field_type(cls: type, name: str) -> Any:
    """The resolved annotation of dataclass field ``name`` of ``cls``."""
    return get_type_hints(cls)[name]


def coerce(tp: Any, value: Any, where: str) -> Any:
    """``value`` (from JSON) converted to the annotated type ``tp``."""
    if dataclasses.is_dataclass(tp) and isinstance(tp, type):
        return _from_json(tp, value, where)
    origin = get_origin(tp)
    if origin in (Union, types.UnionType):
        args = get_args(tp)
        if value is None and type(None) in args:
            return None
        rest = [a for a in args if a is not type(None)]
        return coerce(rest[0], value, where)
    if origin is tuple:
        args = get_args(tp)
        if not isinstance(value, list | tuple) or len(value) != len(args):
            raise ParamError(f"{where}: expected {len(args)} values, got {value!r}")
        return tuple(coerce(a, v, where) for a, v in zip(args, value, strict=True))
    if origin is Literal:
        if value not in get_args(tp):
            raise ParamError(f"{where}: expected one of {get_args(tp)}, got {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ParamError(f"{where}: expected true or false, got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ParamError(f"{where}: expected an integer, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ParamError(f"{where}: expected a number, got {value!r}")
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise ParamError(f"{where}: expected a string, got {value!r}")
        return value
    raise ParamError(f"{where}: cannot read a value of type {tp!r}")


def _from_json(cls: type, data: Any, where: str) -> Any:
    if not isinstance(data, dict):
        raise ParamError(f"{where}: expected an object, got {data!r}")
    hints = get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(set(data) - set(names))
    if unknown:
        raise ParamError(f"{where}: unknown parameter(s) {unknown} (a log from a newer "
                         "companion?)")
    kwargs = {n: coerce(hints[n], data[n], f"{where}.{n}") for n in names if n in data}
    return cls(**kwargs)
