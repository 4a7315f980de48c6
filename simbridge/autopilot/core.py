"""The state under :class:`simbridge.autopilot.commands.Autopilot` and the transitions its
commands and steps share: the target each mode flies, take-off and landing detection, mode
changes, the offboard-loss failsafe, auto-disarm, the (noisy) estimate, and the events it reports.

Physics rate: 200 Hz by default (:data:`DEFAULT_PHYSICS_RATE_HZ`). The competition's controller
and the paper's path planner both run at 200 Hz (T_PP = 5 ms), so one physics step is one control
step is one planner step, and the 5 Hz camera is every 40th step. The fastest closed-loop modes
(attitude ~30 rad/s, rotor lag 0.05 s) are far below the 200 Hz step's limit: a 1 m step flown at
200 Hz stays within 4 mm of the same flight at 2 kHz (tests/simbridge/test_vehicle.py). 400 Hz
would halve the budget for rendering and image processing in the >= 50x real-time lockstep run.
"""

from __future__ import annotations

import logging
import math
from collections import deque
from collections.abc import Sequence

import numpy as np

from simbridge.autopilot.modes import CommandResult, FlightMode, LandedState, Severity
from simbridge.autopilot.rules import AutopilotError, AutopilotRules, EstimateNoise
from simbridge.autopilot.telemetry import AutopilotEvent, VehicleTelemetry
from simbridge.vehicle.controller import create_controller
from simbridge.vehicle.controller_params import ControllerParams
from simbridge.vehicle.quadrotor import MamboParams, Quadrotor
from simbridge.vehicle.rotation import euler_from_quaternion, yaw_from_quaternion

log = logging.getLogger(__name__)

DEFAULT_PHYSICS_RATE_HZ = 200  # see the module docstring
PLANNER_RATE_HZ = 200  # T_PP = 5 ms (paper Table I): the physics rate must be a multiple
CAMERA_RATE_HZ = 5  # T_IPS = 0.2 s (paper Table I): the physics rate must be a multiple

LIFTOFF_HEIGHT_M = 0.05  # above this the vehicle counts as airborne (ours)
TOUCHDOWN_HEIGHT_M = 0.02  # below this, still and descending, it counts as landed (ours)
TAKEOFF_ACCEPT_M = 0.05  # take-off done within this of the target altitude (ours)
LAND_SETPOINT_BELOW_FLOOR_M = 0.3  # LAND pushes the setpoint this far below the floor (ours)

_LOG_LEVEL = {
    Severity.EMERGENCY: logging.CRITICAL,
    Severity.ALERT: logging.CRITICAL,
    Severity.CRITICAL: logging.CRITICAL,
    Severity.ERROR: logging.ERROR,
    Severity.WARNING: logging.WARNING,
    Severity.NOTICE: logging.INFO,
    Severity.INFO: logging.INFO,
    Severity.DEBUG: logging.DEBUG,
}


class _Estimate:
    """The state with estimate noise added (same attributes as a Quadrotor)."""

    __slots__ = (
        "d_m", "e_m", "n_m", "p_rad_s", "q_rad_s", "qw", "qx", "qy", "qz", "r_rad_s",
        "vd_m_s", "ve_m_s", "vn_m_s",
    )  # fmt: skip

    def __init__(self) -> None:
        self.n_m = self.e_m = self.d_m = 0.0
        self.vn_m_s = self.ve_m_s = self.vd_m_s = 0.0
        self.qw, self.qx, self.qy, self.qz = 1.0, 0.0, 0.0, 0.0
        self.p_rad_s = self.q_rad_s = self.r_rad_s = 0.0


class AutopilotCore:
    """The Autopilot's state, built from its constructor's arguments, and its internal
    transitions; :class:`simbridge.autopilot.commands.Autopilot` adds the commands and the
    stepping."""

    def __init__(
        self,
        rules: AutopilotRules | None = None,
        controller: ControllerParams | str = "simulink",
        vehicle: MamboParams | None = None,
        *,
        physics_rate_hz: int = DEFAULT_PHYSICS_RATE_HZ,
        initial_position_ned_m: Sequence[float] = (0.0, 0.0, 0.0),
        initial_yaw_rad: float = 0.0,
        estimate_noise: EstimateNoise | None = None,
        seed: int = 0,
        t0_s: float = 0.0,
    ) -> None:
        if (
            int(physics_rate_hz) != physics_rate_hz
            or physics_rate_hz <= 0
            or physics_rate_hz % PLANNER_RATE_HZ
            or physics_rate_hz % CAMERA_RATE_HZ
        ):
            raise AutopilotError(
                f"physics_rate_hz {physics_rate_hz} must be a positive multiple of the planner's "
                f"{PLANNER_RATE_HZ} Hz and the camera's {CAMERA_RATE_HZ} Hz, e.g. 200 or 400"
            )
        self.rules = rules if rules is not None else AutopilotRules.px4()
        self.vehicle_params = vehicle if vehicle is not None else MamboParams()
        self.physics_rate_hz = int(physics_rate_hz)
        self.dt_s = 1.0 / self.physics_rate_hz
        self.vehicle = Quadrotor(self.vehicle_params, initial_position_ned_m, initial_yaw_rad)
        self.controller = create_controller(controller, self.vehicle_params)
        self.home_ned_m: tuple[float, float, float] = self.vehicle.position_ned_m
        self._noise = estimate_noise if estimate_noise is not None else EstimateNoise()
        self._rng = np.random.default_rng(seed)
        self._normals: list[list[float]] = []
        self._noise_state = [0.0] * 6
        a = math.exp(-self.dt_s / self._noise.correlation_time_s)  # Gauss-Markov, per step
        b = math.sqrt(1.0 - a * a)
        self._noise_gains = (a, b * self._noise.position_std_m, b * self._noise.velocity_std_m_s)
        self._est = _Estimate()
        self._t_s = float(t0_s)
        self._armed = False
        self._mode = FlightMode.HOLD
        self._landed = LandedState.ON_GROUND if self.vehicle.on_ground else LandedState.IN_AIR
        self._failsafe: str | None = None
        self._refusal: str | None = None
        self._events: list[AutopilotEvent] = []
        n, e, d = self.vehicle.position_ned_m
        self._yaw_sp = float(initial_yaw_rad)
        self._hold_sp = (n, e, d)
        self._offboard_sp = (n, e, d)
        self._offboard_yaw = self._yaw_sp
        self._sp_times: deque[float] = deque()
        self._last_sp_t: float | None = None
        self._takeoff_sp = (n, e, d)  # (north, east, target down); ramp in _climb_d
        self._climb_d = d
        self._land_sp = (n, e)
        self._descend_d = d
        self._target: tuple[float, float, float] | None = None
        self._target_yaw_applied = self._yaw_sp
        self._tel_cache: VehicleTelemetry | None = None
        self._truth_cache: VehicleTelemetry | None = None
        self._still_since: float | None = None
        self._idle_since: float | None = None
        self._flew_since_arm = False
        self._update_estimate()

    # ----------------------------------------------------------------- internals
    def _snapshot(
        self,
        pos: tuple[float, float, float],
        vel: tuple[float, float, float],
        quat: tuple[float, float, float, float],
        rates: tuple[float, float, float],
    ) -> VehicleTelemetry:
        roll, pitch, yaw = euler_from_quaternion(*quat)
        return VehicleTelemetry(
            t_s=self._t_s,
            position_ned_m=pos,
            velocity_ned_m_s=vel,
            roll_rad=roll,
            pitch_rad=pitch,
            yaw_rad=yaw,
            quaternion=quat,
            body_rates_rad_s=rates,
            motor_thrusts_n=self.vehicle.thrusts_n,
            landed_state=self._landed,
            armed=self._armed,
            mode=self._mode,
            failsafe_reason=self._failsafe,
            target_position_ned_m=self._target,
            target_yaw_rad=self._target_yaw_applied,
        )

    def _current_yaw(self) -> float:
        e = self._est
        return yaw_from_quaternion(e.qw, e.qx, e.qy, e.qz)

    def _target_yaw(self) -> float:
        if self._mode == FlightMode.OFFBOARD and self._landed != LandedState.TAKEOFF:
            return self._offboard_yaw
        return self._yaw_sp

    def _current_target(self) -> tuple[float, float, float] | None:
        """The position the controller flies to this step; None = motors idle."""
        if not self._armed:
            return None
        mode, landed, dt = self._mode, self._landed, self.dt_s
        if landed == LandedState.TAKEOFF:
            n, e, d_goal = self._takeoff_sp
            self._climb_d = max(d_goal, self._climb_d - self.rules.takeoff_speed_m_s * dt)
            return (n, e, self._climb_d)
        if mode == FlightMode.LAND:
            if landed == LandedState.ON_GROUND:
                return None
            self._descend_d = min(
                LAND_SETPOINT_BELOW_FLOOR_M, self._descend_d + self.rules.land_speed_m_s * dt
            )
            return (self._land_sp[0], self._land_sp[1], self._descend_d)
        if mode == FlightMode.OFFBOARD:
            sp = self._offboard_sp
            if landed == LandedState.ON_GROUND and not (
                self.rules.offboard_can_takeoff and sp[2] < -LIFTOFF_HEIGHT_M
            ):
                return None
            return sp
        if landed == LandedState.ON_GROUND:
            return None
        return self._hold_sp

    def _update_landed(self, t_s: float, target: tuple[float, float, float] | None) -> None:
        v = self.vehicle
        landed = self._landed
        if landed == LandedState.ON_GROUND:
            if target is not None and v.d_m < -LIFTOFF_HEIGHT_M:
                self._landed = LandedState.IN_AIR
                self._flew_since_arm = True
            return
        if landed == LandedState.TAKEOFF:
            if not self._armed:
                self._landed = LandedState.IN_AIR
            else:
                if v.d_m < -LIFTOFF_HEIGHT_M:
                    self._flew_since_arm = True
                self._check_takeoff_done(t_s)
                return
        self._landed = LandedState.LANDING if self._mode == FlightMode.LAND else LandedState.IN_AIR
        descending = target is None or target[2] > -TOUCHDOWN_HEIGHT_M
        still = (
            v.d_m > -TOUCHDOWN_HEIGHT_M
            and abs(v.vd_m_s) < 0.1
            and v.vn_m_s * v.vn_m_s + v.ve_m_s * v.ve_m_s < 0.09
        )
        if not (descending and still):
            self._still_since = None
            return
        if self._still_since is None:
            self._still_since = t_s
        if t_s - self._still_since >= self.rules.land_detect_s:
            self._landed = LandedState.ON_GROUND
            self._still_since = None
            self._idle_since = t_s
            self._say(t_s, Severity.INFO, "Landing detected")

    def _check_takeoff_done(self, t_s: float) -> None:
        n, e, d_goal = self._takeoff_sp
        if self._climb_d > d_goal or abs(self._est.d_m - d_goal) > TAKEOFF_ACCEPT_M:
            return
        self._landed = LandedState.IN_AIR
        if self.rules.takeoff_in_offboard:
            self._offboard_sp = (n, e, d_goal)
            self._offboard_yaw = self._yaw_sp
        else:
            self._mode = FlightMode.HOLD
            self._hold_sp = (n, e, d_goal)
        self._say(t_s, Severity.INFO, f"Takeoff complete at {-d_goal:.2f} m")

    def _leave_takeoff(self) -> None:
        """A mode change interrupts a climb: the vehicle is just flying (or still on the floor)."""
        if self._landed == LandedState.TAKEOFF:
            on_floor = self.vehicle.d_m > -LIFTOFF_HEIGHT_M
            self._landed = LandedState.ON_GROUND if on_floor else LandedState.IN_AIR

    def _enter_hold(self) -> None:
        self._leave_takeoff()
        est = self._est
        self._hold_sp = (est.n_m, est.e_m, min(0.0, est.d_m))
        self._yaw_sp = self._current_yaw()
        self._mode = FlightMode.HOLD

    def _enter_land(self, t_s: float) -> None:
        self._leave_takeoff()
        est = self._est
        self._land_sp = (est.n_m, est.e_m)
        self._descend_d = min(0.0, est.d_m)
        self._yaw_sp = self._current_yaw()
        self._mode = FlightMode.LAND
        if self._landed == LandedState.IN_AIR:
            self._landed = LandedState.LANDING

    def _offboard_lost(self, t_s: float) -> None:
        r = self.rules
        age = math.inf if self._last_sp_t is None else t_s - self._last_sp_t
        action = r.offboard_loss_action
        self._failsafe = "offboard setpoints lost"
        self._say(
            t_s,
            Severity.CRITICAL,
            f"Failsafe: no offboard setpoint for {age:.1f} s (timeout "
            f"{r.offboard_loss_timeout_s:g} s), switching to {action.value}",
        )
        if action == FlightMode.LAND:
            self._enter_land(t_s)
        else:
            self._enter_hold()

    def _auto_disarm(self, t_s: float, idle: bool) -> None:
        if not (self._armed and idle and self._landed == LandedState.ON_GROUND):
            self._idle_since = None
            return
        if self._idle_since is None:
            self._idle_since = t_s
        r = self.rules
        delay = r.disarm_after_land_s if self._flew_since_arm else r.disarm_preflight_s
        if delay is not None and t_s - self._idle_since >= delay:
            what = "after landing" if self._flew_since_arm else "before take-off"
            self._disarm(t_s, f"Auto-disarmed: {delay:g} s on the ground {what}", Severity.INFO)

    def _disarm(self, t_s: float, text: str, severity: Severity) -> None:
        self._armed = False
        self._idle_since = None
        self._leave_takeoff()
        self._say(t_s, severity, text)

    def _prune_stream(self, t_s: float) -> None:
        horizon = t_s - self.rules.offboard_stream_window_s
        times = self._sp_times
        while times and times[0] <= horizon:
            times.popleft()

    def _stream_ok(self, t_s: float) -> bool:
        self._prune_stream(t_s)
        r = self.rules
        if self._last_sp_t is None or t_s - self._last_sp_t > 1.0 / r.offboard_stream_rate_hz:
            return False
        return len(self._sp_times) > r.offboard_stream_rate_hz * r.offboard_stream_window_s

    def _update_estimate(self) -> None:
        v, e, nz = self.vehicle, self._est, self._noise
        e.qw, e.qx, e.qy, e.qz = v.qw, v.qx, v.qy, v.qz
        e.p_rad_s, e.q_rad_s, e.r_rad_s = v.p_rad_s, v.q_rad_s, v.r_rad_s
        if not nz.enabled:
            e.n_m, e.e_m, e.d_m = v.n_m, v.e_m, v.d_m
            e.vn_m_s, e.ve_m_s, e.vd_m_s = v.vn_m_s, v.ve_m_s, v.vd_m_s
            return
        if not self._normals:
            self._normals = self._rng.standard_normal((512, 6)).tolist()
        w = self._normals.pop()
        a, bp, bv = self._noise_gains
        s = self._noise_state
        s[0] = a * s[0] + bp * w[0]
        s[1] = a * s[1] + bp * w[1]
        s[2] = a * s[2] + bp * w[2]
        s[3] = a * s[3] + bv * w[3]
        s[4] = a * s[4] + bv * w[4]
        s[5] = a * s[5] + bv * w[5]
        e.n_m, e.e_m, e.d_m = v.n_m + s[0], v.e_m + s[1], v.d_m + s[2]
        e.vn_m_s, e.ve_m_s, e.vd_m_s = v.vn_m_s + s[3], v.ve_m_s + s[4], v.vd_m_s + s[5]

    def _accept(self, clear_failsafe: bool = False) -> CommandResult:
        self._tel_cache = self._truth_cache = None
        self._refusal = None
        if clear_failsafe:
            self._failsafe = None
        return CommandResult.ACCEPTED

    def _refuse(self, t_s: float, result: CommandResult, text: str) -> CommandResult:
        self._refusal = text
        self._say(t_s, Severity.WARNING, text)
        return result

    def _say(self, t_s: float, severity: Severity, text: str) -> None:
        self._tel_cache = self._truth_cache = None
        self._events.append(AutopilotEvent(t_s, severity, text))
        log.log(_LOG_LEVEL[severity], "t=%.3f %s", t_s, text)
