"""Path planner (paper Algorithm 1): pixel errors in, position setpoints out, every 5 ms.

The camera is nadir and the heading fixed, so an image error maps onto the local frame through
the heading alone: e_x (pixels, image up = body forward) and e_y (image right = body right)
rotate by yaw into north/east. The paper flies at yaw 0, where the rotation is the identity.
"""

from __future__ import annotations

import math

from companion.core.params import PlannerParams, TrackingParams
from companion.core.types import Setpoint, Telemetry


def lead_setpoint(
    telemetry: Telemetry, error_px: tuple[float, float], gain_m_per_px: float, height_m: float,
    yaw_rad: float,
) -> Setpoint:
    """Setpoint = current position + gain * error (rotated into NED), at ``height_m``."""
    e_forward, e_right = error_px[0] * gain_m_per_px, error_px[1] * gain_m_per_px
    c, s = math.cos(telemetry.yaw_rad), math.sin(telemetry.yaw_rad)
    north, east, _ = telemetry.position_ned_m
    return Setpoint(north + c * e_forward - s * e_right, east + s * e_forward + c * e_right,
                    -height_m, yaw_rad)


class DerivativeKick:
    """The authors' model's kick: a jump in pixel error adds a short extra lead.

    When the error changes by at least ``kick_threshold_px`` between two frames, the planner
    adds ``kick_gain_m_per_px * delta`` for ``kick_duration_s``. Off when the gain is 0.
    """

    def __init__(self, params: PlannerParams) -> None:
        self._params = params
        self._last_error: tuple[float, float] | None = None
        self._kick_px = (0.0, 0.0)
        self._until_s = -math.inf

    def on_error(self, t_s: float, error_px: tuple[float, float]) -> None:
        """Feed the error of a new frame."""
        p = self._params
        if self._last_error is not None and p.kick_gain_m_per_px > 0:
            delta = (error_px[0] - self._last_error[0], error_px[1] - self._last_error[1])
            if math.hypot(*delta) >= p.kick_threshold_px:
                self._kick_px = delta
                self._until_s = t_s + p.kick_duration_s
        self._last_error = error_px

    def extra_px(self, t_s: float) -> tuple[float, float]:
        """Kick, expressed as pixels of error at the planner's alpha, active at ``t_s``."""
        p = self._params
        if t_s >= self._until_s or p.kick_gain_m_per_px == 0:
            return (0.0, 0.0)
        scale = p.kick_gain_m_per_px / p.alpha_m_per_px
        return (self._kick_px[0] * scale, self._kick_px[1] * scale)


class FloorTargetApproach:
    """Flies onto a point of the floor (Redline's marker approach).

    The horizontal target is the point less ``marker_damping_s`` x velocity (the competition's
    controller rings on a bare position step), plus the integral of the error left over,
    which cancels an autopilot's steady offset (ArduPilot holds a few centimetres short of a
    position target, and the marker's tolerance is 1.7 cm).
    """

    def __init__(self, params: TrackingParams) -> None:
        self._params = params
        self.reset()

    def reset(self) -> None:
        self._offset = (0.0, 0.0)
        self._last_s: float | None = None

    def target_ne(
        self, t_s: float, telemetry: Telemetry, point_ne: tuple[float, float]
    ) -> tuple[float, float]:
        """Where to command the vehicle at ``t_s`` to bring it over ``point_ne``."""
        p = self._params
        north, east, _ = telemetry.position_ned_m
        vn, ve, _ = telemetry.velocity_ned_m_s
        en, ee = point_ne[0] - north, point_ne[1] - east
        if self._last_s is not None and math.hypot(en, ee) <= p.marker_integral_max_m:
            k = p.marker_integral_per_s * min(t_s - self._last_s, 0.1)  # near it only: no windup
            on, oe = self._offset[0] + k * en, self._offset[1] + k * ee
            scale = min(1.0, p.marker_integral_max_m / max(math.hypot(on, oe), 1e-12))
            self._offset = (on * scale, oe * scale)
        self._last_s = t_s
        tau = p.marker_damping_s
        return point_ne[0] - tau * vn + self._offset[0], point_ne[1] - tau * ve + self._offset[1]
