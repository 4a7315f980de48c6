"""What the companion waits for before it arms, in words a user can act on, said as it changes.

A cold SITL takes tens of seconds to get a position estimate (docs/mavlink.md, 'Waiting for the
estimator'): ArduPilot's EKF3 first sets its origin (GPS_GLOBAL_ORIGIN), then flags a position
in EKF_STATUS_REPORT and starts LOCAL_POSITION_NED; PX4 reports its estimator in
ESTIMATOR_STATUS and publishes LOCAL_POSITION_NED once it has a position. :func:`waiting_for`
turns what a driver kept (:class:`~companion.adapters.vehicle_state.VehicleState`) into the
reasons the vehicle is not ready yet; :class:`ReadyReport` logs them each time they change.
"""

from __future__ import annotations

import logging

from companion.adapters.vehicle_state import VehicleState

log = logging.getLogger(__name__)

# EKF_STATUS_FLAGS and ESTIMATOR_STATUS_FLAGS share their bits 0-9 (docs/mavlink.md)
_ATTITUDE, _POS_HORIZ_REL, _POS_HORIZ_ABS, _CONST_POS_MODE = 1, 8, 16, 128
NO_POSITION = "no position (no LOCAL_POSITION_NED yet)"
NO_ORIGIN = "EKF origin not set (no GPS_GLOBAL_ORIGIN yet)"
NO_HOME = "no HOME_POSITION (home not set)"
READY_HINT = ("; a cold SITL can take a minute: wait longer with --ready-timeout S "
              "(runtime.ready_timeout_s)")


def estimator_problem(flags: int) -> str | None:
    """What estimator status ``flags`` say is missing for a position to fly on (an attitude, a
    horizontal position, not the constant-position mode of an estimator without GPS); None
    when nothing is. Other bits (velocities, heights) vary with the sensors and do not stop a
    flight the autopilot itself would allow."""
    problems = []
    if not flags & _ATTITUDE:
        problems.append("no attitude")
    if flags & _CONST_POS_MODE:
        problems.append("constant-position mode (no GPS yet)")
    if not flags & (_POS_HORIZ_REL | _POS_HORIZ_ABS):
        problems.append("no horizontal position")
    return ", ".join(problems) or None


def waiting_for(state: VehicleState, origin_reported: bool) -> list[str]:
    """Why the vehicle is not ready to fly, the estimator's reasons first (empty: ready);
    ``origin_reported``: the vehicle sends GPS_GLOBAL_ORIGIN once it has one (ArduPilot) and
    the driver keeps it."""
    reasons = []
    if state.position is None and origin_reported and not state.origin:
        reasons.append(NO_ORIGIN)
    if state.estimator is not None:
        name, flags = state.estimator
        problem = estimator_problem(flags)
        if problem is not None:
            reasons.append(f"position not valid ({name} flags 0x{flags:04x}: {problem})")
    if state.position is None:
        if state.local_position_ok is False and state.estimator is None:
            reasons.append("position not valid (MAVSDK health: local position not OK)")
        reasons.append(NO_POSITION)
    if state.yaw_rad is None:
        reasons.append("no ATTITUDE")
    if not state.home:
        reasons.append(NO_HOME)
    return reasons


class ReadyReport:
    """Logs what the companion waits for, once at the start and again whenever it changes."""

    def __init__(self, vehicle: str) -> None:
        self._vehicle = vehicle
        self._said: list[str] | None = None

    def update(self, reasons: list[str], waited_s: float) -> None:
        if reasons and reasons != self._said:
            log.info("waiting for %s (%.0f s so far): %s", self._vehicle, waited_s,
                     "; ".join(reasons))
            self._said = reasons

    def ready(self, waited_s: float) -> None:
        if self._said:
            log.info("%s ready after %.1f s", self._vehicle, waited_s)
