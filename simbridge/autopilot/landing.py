"""Lift-off and touch-down: the heights that tell airborne from landed, and the stillness timer
that declares a landing."""

from __future__ import annotations

from simbridge.vehicle.quadrotor import Quadrotor

LIFTOFF_HEIGHT_M = 0.05  # above this the vehicle counts as airborne (ours)
TOUCHDOWN_HEIGHT_M = 0.02  # below this, still and descending, it counts as landed (ours)
_STILL_VERTICAL_M_S = 0.1  # "still": slower than this vertically (ours)
_STILL_HORIZONTAL2_M2_S2 = 0.09  # and than 0.3 m/s horizontally, squared (ours)


class TouchdownDetector:
    """Landed = on the floor, still, and not asked to climb, for ``land_detect_s``."""

    def __init__(self, land_detect_s: float) -> None:
        self.land_detect_s = land_detect_s
        self._still_since: float | None = None

    def landed(
        self, t_s: float, v: Quadrotor, target: tuple[float, float, float] | None
    ) -> bool:
        """Whether this step completes a landing (the timer then starts over)."""
        descending = target is None or target[2] > -TOUCHDOWN_HEIGHT_M
        still = (
            v.d_m > -TOUCHDOWN_HEIGHT_M
            and abs(v.vd_m_s) < _STILL_VERTICAL_M_S
            and v.vn_m_s * v.vn_m_s + v.ve_m_s * v.ve_m_s < _STILL_HORIZONTAL2_M2_S2
        )
        if not (descending and still):
            self._still_since = None
            return False
        if self._still_since is None:
            self._still_since = t_s
        if t_s - self._still_since >= self.land_detect_s:
            self._still_since = None
            return True
        return False
