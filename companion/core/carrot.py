"""Redline's follower: a carrot that moves along the mapped line at the planned speed
(docs/algorithm.md, 'Redline's trajectory').

Every planner step the carrot advances by the planned speed x dt along the newest
:class:`~companion.core.line_map.LineMap`, kept within ``lag_max_m`` behind and
``lead_max_m`` ahead of the vehicle's own point on the map; a new map takes the carrot over
where it is on the floor. The planned speed is the profile's where the vehicle will be
``speed_lead_s`` from now, at its speed: the stopping rule holds for the vehicle, not for the
carrot ahead of it, and braking starts that much early. The setpoint's feed-forward velocity
is the carrot's, at that speed. Its position
is the carrot, moved across the line by ``cross_gain`` x the vehicle's offset from it, plus
``autopilot_lag_s`` x v_carrot + ``velocity_damping_s`` x (v_carrot - v_vehicle): a
position-only PD loop with D/P = ``autopilot_lag_s`` then flies the carrot's velocity, with
more velocity feedback than its own D. An autopilot that flies the feed-forward velocity
itself wants ``autopilot_lag_s`` = 0 and keeps the damping term.
"""

from __future__ import annotations

from companion.core.line_map import LineMap
from companion.core.params import TrajectoryParams
from companion.core.speed_profile import SpeedProfile
from companion.core.types import Setpoint, Telemetry


class CarrotFollower:
    """Follows the newest map of the line; see the module docstring."""

    def __init__(self, params: TrajectoryParams) -> None:
        self.params = params
        self.line: LineMap | None = None
        self._profile: SpeedProfile | None = None
        self._carrot_s: float | None = None  # the carrot's arc length on ``line``
        self._carrot_v = 0.0  # the profile's speed at ``_carrot_s``, once that is set
        self._last_s: float | None = None

    def reset(self) -> None:
        """Forget the carrot (it starts again at the vehicle's point on the map)."""
        self._carrot_s, self._last_s = None, None

    def on_map(self, line: LineMap, marker_ne: tuple[float, float] | None) -> None:
        """Take a new map; one that ends on the marker ends at its centre."""
        if marker_ne is not None and len(line.points) > 1:
            s_marker = line.project(*marker_ne)
            near = line.point_at(s_marker)
            off = ((near[0] - marker_ne[0]) ** 2 + (near[1] - marker_ne[1]) ** 2) ** 0.5
            if off <= self.params.marker_end_m and line.length_m - s_marker <= \
                    self.params.marker_end_m:
                line = line.truncated(s_marker)
        if self._carrot_s is not None and self.line is not None:
            self._carrot_s = line.project(*self.line.point_at(self._carrot_s))
        self.line = line
        self._profile = SpeedProfile(self.params, line)
        if self._carrot_s is not None:
            self._carrot_v = self._profile.speed_at(self._carrot_s)

    def setpoint(
        self, t_s: float, telemetry: Telemetry, height_m: float, yaw_rad: float
    ) -> Setpoint | None:
        """Where to fly at ``t_s``: the carrot, with its velocity; None without a map, or with
        the vehicle within ``stall_m`` of the map's end (the pilot then leads at the VTP)."""
        line, profile = self.line, self._profile
        if line is None or profile is None:
            return None
        p = self.params
        north, east, _ = telemetry.position_ned_m
        s_vehicle = line.project(north, east)
        if line.length_m - s_vehicle < p.stall_m:
            self.reset()
            return None
        dt = 0.0 if self._last_s is None else min(max(t_s - self._last_s, 0.0), 0.1)
        s = s_vehicle if self._carrot_s is None else self._carrot_s + self._carrot_v * dt
        s = min(max(s, s_vehicle - p.lag_max_m), s_vehicle + p.lead_max_m, line.length_m)
        vel_n, vel_e, _ = telemetry.velocity_ned_m_s
        # the stopping rule at the vehicle, where it will be speed_lead_s from now
        v_now = (vel_n * vel_n + vel_e * vel_e) ** 0.5
        speed = profile.speed_at(s_vehicle + v_now * p.speed_lead_s)
        self._carrot_s, self._carrot_v, self._last_s = s, speed, t_s
        cn, ce, dn, de = line.pose_at(s)
        vn, ve = speed * dn, speed * de
        lag, damp = p.autopilot_lag_s, p.velocity_damping_s
        across = p.cross_gain * ((ce - east) * dn - (cn - north) * de)  # left of the line: > 0
        # every field in order, by tuple.__new__: half the time of Setpoint's own __new__
        return tuple.__new__(Setpoint, (cn - across * de + lag * vn + damp * (vn - vel_n),
                                        ce + across * dn + lag * ve + damp * (ve - vel_e),
                                        -height_m, yaw_rad, (vn, ve, 0.0)))

