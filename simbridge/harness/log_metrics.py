"""A companion flight log measured by the simulator's metrics, and the track it flew.

The metrics have one definition (:func:`simbridge.lockstep.metrics.compute_metrics`): a log is
turned into a :class:`FlightRecord` and measured like a lockstep flight. Positions are the
autopilot's estimate as the companion received it (the telemetry), not ground truth.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from companion.flightlog import FlightLog
from companion.flightlog.series import FlightSeries, flight_series
from simbridge.lockstep.metrics import FlightRecord, compute_metrics
from simbridge.world.track import Track, parse_track_csv, resolve_track


def flight_track(flight: FlightLog, name_or_csv: str | None = None,
                 origin_ne_m: tuple[float, float] = (0.0, 0.0),
                 yaw_deg: float = 0.0) -> Track | None:
    """The track ``name_or_csv``, else the one the log carries (lockstep), else None; placed in
    the vehicle's local frame with its origin at ``origin_ne_m``, its north axis turned
    ``yaw_deg`` clockwise (``simbridge camera --offset, --yaw``)."""
    track = None
    if name_or_csv:
        track = resolve_track(name_or_csv)
    elif flight.track_csv:
        name = flight.metadata.get("redline.track", {}).get("name", "recorded")
        track = parse_track_csv(flight.track_csv, name, source=f"{flight.path} (redline.track)")
    if track is None or (origin_ne_m == (0.0, 0.0) and yaw_deg == 0.0):
        return track
    return track.placed(origin_ne_m, math.radians(yaw_deg))


def _pilot_failure(series: FlightSeries) -> str | None:
    for state, reason in zip(series.state, series.reason, strict=True):
        if reason and state in ("SAFE_LANDING", "LANDED"):
            return reason
    return None


def flight_record(flight: FlightLog, series: FlightSeries, track: Track) -> FlightRecord:
    """The log as simbridge's :class:`FlightRecord`, so the metrics are the simulator's."""
    td = series.touchdown()
    outcome = flight.outcome or {}
    failsafe = None
    code = outcome.get("code_name")
    if code not in (None, "OK"):  # a real flight that ended in trouble
        failsafe = f"{code}: {outcome.get('message')}"
    return FlightRecord(
        track=track, t_s=series.t_s, position_ned_m=series.position_ned_m,
        velocity_ned_m_s=series.velocity_ned_m_s, setpoint_ned_m=series.setpoint_ned_m,
        state=series.state, following=series.following, takeoff_s=0.0,
        touchdown_s=td[0] if td else None, touchdown_ne_m=(td[1], td[2]) if td else None,
        failsafe=failsafe, pilot_failure=_pilot_failure(series), timed_out=td is None,
        sim_time_s=flight.duration_s, wall_time_s=math.nan, frames=len(series.frame_t_s))


def _time_in_state(series: FlightSeries) -> dict[str, float]:
    out: dict[str, float] = {}
    if len(series.t_s) > 1:
        dt = np.diff(series.t_s, append=series.t_s[-1])
        for st, d in zip(series.state, dt, strict=True):
            out[st] = round(out.get(st, 0.0) + float(d), 3)
    return out


def flight_metrics(flight: FlightLog, track: Track | None) -> dict[str, Any]:
    """Every metric the log supports (path and landing errors only with a track)."""
    series = flight_series(flight)
    td = series.touchdown()
    follow_frames = np.isin(np.searchsorted(series.t_s, series.frame_t_s, side="right") - 1,
                            np.flatnonzero(series.following))
    period = np.diff(series.t_s)
    out: dict[str, Any] = {
        "log": str(flight.path),
        "source": flight.flight.get("source"),
        "truncated": flight.truncated,
        "duration_s": round(flight.duration_s, 3),
        "mission_time_s": round(td[0], 3) if td else None,
        "touchdown_ne_m": [round(td[1], 4), round(td[2], 4)] if td else None,
        "final_state": series.state[-1] if series.state else None,
        "pilot_failure": _pilot_failure(series),
        "frames": len(series.frame_t_s),
        "steps": len(series.t_s),
        "planner_period_mean_s": float(period.mean()) if period.size else None,
        "planner_period_max_s": float(period.max()) if period.size else None,
        "vtp_found_while_following": (float(series.flag_vtp[follow_frames].mean())
                                      if follow_frames.any() else None),
        "vtp_e_y_px_rms_following": (
            float(np.sqrt(np.nanmean(series.error_px[follow_frames, 1] ** 2)))
            if follow_frames.any() and series.flag_vtp[follow_frames].any() else None),
        "marker_frames": int(series.flag_marker.sum()),
        "time_in_state_s": _time_in_state(series),
        "outcome": flight.outcome,
    }
    if track is not None:
        m = compute_metrics(flight_record(flight, series, track))
        out["track"] = track.name
        out.update({k: m.as_dict()[k] for k in (
            "success", "failure", "path_error_mean_m", "path_error_rms_m", "path_error_max_m",
            "landing_error_m")})
    return out
