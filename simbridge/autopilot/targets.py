"""What each flight mode flies: the setpoints the commands set (from the estimate) and the
position target of every step (the take-off climb and the landing descent are ramps). An
OFFBOARD target may carry a velocity, the controller's feed-forward (docs/mavlink.md,
'SET_POSITION_TARGET_LOCAL_NED'); every other target is a position alone."""

from __future__ import annotations

from simbridge.autopilot.landing import LIFTOFF_HEIGHT_M
from simbridge.autopilot.modes import FlightMode, LandedState
from simbridge.autopilot.rules import AutopilotRules
from simbridge.vehicle.quadrotor import KinematicState

TAKEOFF_ACCEPT_M = 0.05  # take-off done within this of the target altitude (ours)
LAND_SETPOINT_BELOW_FLOOR_M = 0.3  # LAND pushes the setpoint this far below the floor (ours)

Vec3 = tuple[float, float, float]
# The members every step compares against, read once (docs/design.md, "Two ways to fly
# the simulator").
_OFFBOARD, _LAND = FlightMode.OFFBOARD, FlightMode.LAND
_ON_GROUND, _TAKEOFF = LandedState.ON_GROUND, LandedState.TAKEOFF


class Setpoints:
    """The per-mode setpoints (NED, m; yaw rad)."""

    def __init__(self, rules: AutopilotRules, dt_s: float, start: Vec3, yaw_rad: float) -> None:
        self.rules = rules
        self.dt_s = dt_s
        n, e, d = start
        self.yaw = float(yaw_rad)  # HOLD, TAKEOFF and LAND fly this yaw
        self.hold = start
        self.offboard = start
        self.offboard_yaw = self.yaw
        self.offboard_velocity: Vec3 | None = None  # the OFFBOARD target's feed-forward
        self._velocity_t_s = 0.0  # when it came
        self.takeoff = start  # (north, east, target down); the climb ramps toward it
        self.climb_d = d
        self.land_ne = (n, e)
        self.descend_d = d
        self.land_hold_d: float | None = None  # precision landing: hold this height, not descend

    def hold_here(self, est: KinematicState, yaw_rad: float) -> None:
        self.hold = (est.n_m, est.e_m, min(0.0, est.d_m))
        self.yaw = yaw_rad

    def land_here(self, est: KinematicState, yaw_rad: float) -> None:
        self.land_ne = (est.n_m, est.e_m)
        self.descend_d = min(0.0, est.d_m)
        self.land_hold_d = None
        self.yaw = yaw_rad

    def take_off_here(
        self, est: KinematicState, altitude_m: float, vehicle_d_m: float, yaw_rad: float
    ) -> None:
        self.takeoff = (est.n_m, est.e_m, -altitude_m)
        self.climb_d = min(0.0, vehicle_d_m)
        self.yaw = yaw_rad

    def offboard_here(self, est: KinematicState, yaw_rad: float) -> None:
        self.offboard_at((est.n_m, est.e_m, min(0.0, est.d_m)), yaw_rad)

    def offboard_at(self, position: Vec3, yaw_rad: float | None = None,
                    velocity: Vec3 | None = None, t_s: float = 0.0) -> None:
        """The OFFBOARD target: a position (yaw None: keep), with ``velocity`` (m/s, NED; None:
        a position alone) as of ``t_s``."""
        self.offboard = position
        if yaw_rad is not None:
            self.offboard_yaw = yaw_rad
        self.offboard_velocity = velocity
        self._velocity_t_s = t_s

    def climbed(self, est_d_m: float) -> bool:
        """The climb has reached the take-off altitude, and the estimate is near it."""
        d_goal = self.takeoff[2]
        return not (self.climb_d > d_goal or abs(est_d_m - d_goal) > TAKEOFF_ACCEPT_M)

    def flown(self, mode: FlightMode, landed: LandedState, armed: bool, t_s: float,
              ) -> tuple[Vec3 | None, float, Vec3 | None]:
        """This step's (position target, yaw, feed-forward velocity). The target is None while
        disarmed or idle on the floor (motors idle); asking advances the ramps. One call, as
        every physics step needs all three."""
        yaw = self.offboard_yaw if mode is _OFFBOARD and landed is not _TAKEOFF else self.yaw
        if not armed:
            return None, yaw, None
        rules, dt = self.rules, self.dt_s
        if landed is _TAKEOFF:
            n, e, d_goal = self.takeoff
            self.climb_d = max(d_goal, self.climb_d - rules.takeoff_speed_m_s * dt)
            return (n, e, self.climb_d), yaw, None
        if mode is _LAND:
            if landed is _ON_GROUND:
                return None, yaw, None
            if self.land_hold_d is not None:  # the descent resumes from this height
                self.descend_d = self.land_hold_d
                return (self.land_ne[0], self.land_ne[1], self.land_hold_d), yaw, None
            self.descend_d = min(
                LAND_SETPOINT_BELOW_FLOOR_M, self.descend_d + rules.land_speed_m_s * dt
            )
            return (self.land_ne[0], self.land_ne[1], self.descend_d), yaw, None
        if mode is _OFFBOARD:
            sp = self.offboard
            if landed is _ON_GROUND and not (
                rules.offboard_can_takeoff and sp[2] < -LIFTOFF_HEIGHT_M
            ):
                return None, yaw, None
            return sp, yaw, self.target_velocity(mode, landed, t_s)
        if landed is _ON_GROUND:
            return None, yaw, None
        return self.hold, yaw, None

    def target_velocity(self, mode: FlightMode, landed: LandedState, t_s: float) -> Vec3 | None:
        """This step's feed-forward velocity: the OFFBOARD target's, unless it has timed out."""
        v = self.offboard_velocity
        if v is None or mode != FlightMode.OFFBOARD or landed == LandedState.TAKEOFF:
            return None
        timeout = self.rules.feed_forward_timeout_s
        if timeout is not None and t_s - self._velocity_t_s > timeout:
            return None
        return v
