"""The simulated autopilot: arming, modes, take-off, landing, failsafes, on an injected clock.

Every method takes the time ``t_s`` from the caller (wall clock in real time, simulated clock in
lockstep runs); nothing here reads a clock or sleeps, so one seed gives one trajectory, bit for
bit. The personas (PX4, ArduPilot Copter) translate MAVLink to and from this class;
:class:`~simbridge.autopilot.rules.AutopilotRules` holds where the stacks differ (docs/mavlink.md).
It owns the flight state (armed, mode, landed state, failsafe); its parts keep the rest:
:mod:`.estimate`, :mod:`.targets`, :mod:`.offboard`, :mod:`.landing`, :mod:`.disarm`,
:mod:`.events`, :mod:`.physics_rate`, :mod:`.precland`. Faults on purpose come through
:meth:`Autopilot.failsafe` and :meth:`Autopilot.shift_estimate`."""

from __future__ import annotations

import math
from collections.abc import Sequence

from simbridge.autopilot.disarm import AutoDisarm
from simbridge.autopilot.estimate import NoisyEstimator
from simbridge.autopilot.events import EventLog
from simbridge.autopilot.landing import LIFTOFF_HEIGHT_M, TouchdownDetector
from simbridge.autopilot.modes import CommandResult, FlightMode, LandedState, Severity
from simbridge.autopilot.offboard import SetpointStream
from simbridge.autopilot.physics_rate import (
    DEFAULT_PHYSICS_RATE_HZ,
    checked_physics_rate,
    steps_in,
)
from simbridge.autopilot.precland import PrecisionLanding
from simbridge.autopilot.rules import AutopilotError, AutopilotRules, EstimateNoise
from simbridge.autopilot.targets import Setpoints, Vec3
from simbridge.autopilot.telemetry import AutopilotEvent, VehicleTelemetry
from simbridge.vehicle.controller import create_controller
from simbridge.vehicle.controller_params import ControllerParams
from simbridge.vehicle.quadrotor import KinematicState, MamboParams, Quadrotor
from simbridge.vehicle.rotation import AttitudeTerms, attitude_terms, yaw_from_quaternion

_IDLE = (0.0, 0.0, 0.0, 0.0)
_new = tuple.__new__
# The members every step compares against, read once (docs/design.md, "Two ways to fly
# the simulator").
_OFFBOARD, _LAND = FlightMode.OFFBOARD, FlightMode.LAND
_ON_GROUND, _TAKEOFF = LandedState.ON_GROUND, LandedState.TAKEOFF
_IN_AIR, _LANDING = LandedState.IN_AIR, LandedState.LANDING


class Autopilot:
    """Vehicle + controller + flight-mode rules, stepped at a fixed physics rate."""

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
        self.physics_rate_hz = checked_physics_rate(physics_rate_hz)
        self.rules = rules if rules is not None else AutopilotRules.px4()
        self.vehicle_params = vehicle if vehicle is not None else MamboParams()
        self.dt_s = 1.0 / self.physics_rate_hz
        self.vehicle = Quadrotor(self.vehicle_params, initial_position_ned_m, initial_yaw_rad)
        self.controller = create_controller(controller, self.vehicle_params)
        self.home_ned_m: Vec3 = self.vehicle.position_ned_m
        noise = estimate_noise if estimate_noise is not None else EstimateNoise()
        self._estimator = NoisyEstimator(noise, self.dt_s, seed)
        self._est = self._estimator.update(self.vehicle)
        self._setpoints = Setpoints(self.rules, self.dt_s, self.home_ned_m, initial_yaw_rad)
        self._stream = SetpointStream(self.rules)
        self._touchdown = TouchdownDetector(self.rules.land_detect_s)
        self._auto_disarm = AutoDisarm(self.rules)
        self._events = EventLog()
        self._t_s = float(t0_s)
        self._armed = False
        self._mode = FlightMode.HOLD
        self._landed = LandedState.ON_GROUND if self.vehicle.on_ground else LandedState.IN_AIR
        self._failsafe: str | None = None
        self.precland: PrecisionLanding | None = None  # the stack's (its persona sets it)
        self.precision = False  # in LAND: the precision landing (PX4 PRECLAND, ArduPilot PLND)
        self._refusal: str | None = None
        self._target: Vec3 | None = None
        self._target_yaw = self._setpoints.yaw
        self._tel_cache: VehicleTelemetry | None = None
        self._truth_cache: VehicleTelemetry | None = None
        # the estimate's attitude_terms for yaw target _attitude_yaw, from its snapshot: the
        # next step's controller takes them (for that target) instead of working them out again
        self._attitude: AttitudeTerms | None = None
        self._attitude_yaw = math.nan

    # ----------------------------------------------------------------- state
    @property
    def t_s(self) -> float:
        """The time of the last step (or of construction)."""
        return self._t_s

    @property
    def armed(self) -> bool:
        return self._armed

    @property
    def mode(self) -> FlightMode:
        return self._mode

    @property
    def target_velocity_ned_m_s(self) -> Vec3 | None:
        """The feed-forward velocity flown now (None: a position target alone)."""
        return self._setpoints.target_velocity(self._mode, self._landed, self._t_s)

    @property
    def landed_state(self) -> LandedState:
        return self._landed

    @property
    def failsafe_reason(self) -> str | None:
        """Why the last failsafe fired; cleared by the next accepted command."""
        return self._failsafe

    @property
    def refusal_reason(self) -> str | None:
        """Why the last command was refused (None after an accepted one)."""
        return self._refusal

    @property
    def events(self) -> tuple[AutopilotEvent, ...]:
        """Pending human messages, oldest first (not drained)."""
        return self._events.pending

    def pop_events(self) -> list[AutopilotEvent]:
        """Pending human messages, oldest first; empties the queue."""
        return self._events.pop()

    def steps_per_period(self, period_s: float) -> int:
        """Physics steps in ``period_s``; raises if the period is not a whole number of steps."""
        return steps_in(period_s, self.physics_rate_hz)

    # ----------------------------------------------------------------- commands
    def arm(self, t_s: float) -> CommandResult:
        """Arm the motors (only on the floor); the pre-flight auto-disarm timer starts."""
        if self._armed:
            return self._accept()
        if self._landed != LandedState.ON_GROUND:
            return self._refuse(t_s, CommandResult.DENIED, "Arming denied: vehicle is not landed")
        self._armed = True
        self._auto_disarm.armed(t_s)
        self._say(t_s, Severity.INFO, "Armed")
        return self._accept()

    def disarm(self, t_s: float, force: bool = False) -> CommandResult:
        """Stop the motors; in the air only with ``force`` (the vehicle then falls)."""
        if not self._armed:
            return self._accept()
        if self._landed != LandedState.ON_GROUND and not force:
            return self._refuse(t_s, CommandResult.DENIED, "Disarming denied: not landed "
                                "(land first, or force-disarm to cut the motors)")
        if self._landed == LandedState.ON_GROUND:
            self._disarm(t_s, "Disarmed", Severity.INFO)
        else:
            self._disarm(t_s, "Disarmed in flight (forced): motors stopped", Severity.CRITICAL)
        return self._accept()

    def takeoff(self, t_s: float, altitude_m: float | None = None) -> CommandResult:
        """Climb to ``altitude_m`` above the floor (None/NaN: the rules' take-off altitude)."""
        r = self.rules
        alt = r.takeoff_altitude_m if altitude_m is None or math.isnan(altitude_m) else altitude_m
        refusal = r.takeoff_denied(self._armed, self._landed is _ON_GROUND,
                                   self._mode is _OFFBOARD, alt)
        if refusal is not None:
            return self._refuse(t_s, r.takeoff_refusal, refusal)
        self._setpoints.take_off_here(self._est, alt, self.vehicle.d_m, self._current_yaw())
        self._landed = LandedState.TAKEOFF
        if not r.takeoff_in_offboard:
            self._mode = FlightMode.TAKEOFF
        self._say(t_s, Severity.INFO, f"Takeoff to {alt:.2f} m")
        return self._accept(clear_failsafe=True)

    def land(self, t_s: float) -> CommandResult:
        """Descend at the rules' land speed, holding the current north/east."""
        self._enter_land()
        return self._accept(clear_failsafe=True)

    def precision_land(self, t_s: float) -> CommandResult:
        """Land, steered by the landing targets (:attr:`precland`, ``precland.targets``)."""
        assert self.precland is not None
        self._enter_land()
        self.precision = True
        self.precland.start(t_s, self._est)
        return self._accept(clear_failsafe=True)

    def set_mode(self, t_s: float, mode: FlightMode) -> CommandResult:
        """Switch mode. OFFBOARD may need a setpoint stream first (see :attr:`refusal_reason`);
        TAKEOFF and LAND are :meth:`takeoff` and :meth:`land`; HOLD holds the current position."""
        if mode == FlightMode.TAKEOFF:
            return self.takeoff(t_s, None)
        if mode == FlightMode.LAND:
            return self.land(t_s)
        if mode == FlightMode.HOLD:
            self._enter_hold()
            return self._accept(clear_failsafe=True)
        if self._mode == FlightMode.OFFBOARD:
            return self._accept()
        refusal = self._stream.refusal(t_s)
        if refusal is not None:
            return self._refuse(t_s, CommandResult.TEMPORARILY_REJECTED, refusal)
        self._leave_takeoff()
        if not self.rules.offboard_uses_streamed_target:
            self._setpoints.offboard_here(self._est, self._current_yaw())
        self._mode = FlightMode.OFFBOARD
        return self._accept(clear_failsafe=True)

    def set_position_target(
        self, t_s: float, north_m: float, east_m: float, down_m: float,
        yaw_rad: float | None = None, velocity_ned_m_s: Vec3 | None = None,
    ) -> bool:
        """An OFFBOARD target (NED, yaw None/NaN: keep), with a feed-forward velocity (m/s, NED;
        None: a position alone). Counts as proof of life in any mode.

        Returns False when the target is not finite (it is dropped, with a warning event).
        """
        isfinite = math.isfinite
        if not (isfinite(north_m) and isfinite(east_m) and isfinite(down_m)
                and (velocity_ned_m_s is None or all(map(isfinite, velocity_ned_m_s)))):
            self._say(t_s, Severity.WARNING, "Position target with NaN/inf dropped")
            return False
        self._stream.record(t_s)
        rules = self.rules
        if not rules.offboard_uses_streamed_target and self._mode is not _OFFBOARD:
            return True  # ArduPilot: ignored outside GUIDED
        if rules.takeoff_in_offboard and self._landed is _TAKEOFF:
            return True  # ArduPilot: the guided take-off finishes first
        yaw = float(yaw_rad) if yaw_rad is not None and math.isfinite(yaw_rad) else None
        self._setpoints.offboard_at((float(north_m), float(east_m), float(down_m)), yaw,
                                    velocity_ned_m_s, t_s)
        return True

    # ----------------------------------------------------------------- stepping
    def step(self, t_s: float) -> None:
        """Advance one fixed physics step (``dt_s``). ``t_s`` stamps the step on the caller's
        clock (non-decreasing); the rules' timers (failsafe, land detection, auto-disarm) use it."""
        if t_s < self._t_s:
            raise AutopilotError(f"step at t_s={t_s} is before the last step at {self._t_s}")
        self._t_s = t_s
        if self._mode is _OFFBOARD and self._armed and self._stream.lost(t_s):
            self._offboard_lost(t_s)
        self._tel_cache = self._truth_cache = None
        sp = self._setpoints
        if self.precision and self._mode is _LAND and self.precland is not None:
            self.precland.guide(t_s, self._est, sp, self._say)
        target, yaw, ff = sp.flown(self._mode, self._landed, self._armed, t_s)
        if target is not None:
            att = self._attitude if yaw == self._attitude_yaw else None  # the telemetry's
            cmd = self.controller.update(self.dt_s, self._est, target, yaw, ff, att)
        else:
            cmd = _IDLE
            self.controller.reset()
        self._target = target
        self._target_yaw = yaw
        v = self.vehicle
        v.step(self.dt_s, cmd)
        self._attitude = None
        if self._est is not v:  # while exact, the estimate is the vehicle itself
            self._est = self._estimator.update(v)
        self._update_landed(t_s, target)
        if self._armed and target is None and self._landed == LandedState.ON_GROUND:
            text = self._auto_disarm.due(t_s)
            if text is not None:
                self._disarm(t_s, text, Severity.INFO)
        else:
            self._auto_disarm.stop()

    def telemetry(self) -> VehicleTelemetry:
        """What the autopilot reports: its (possibly noisy) estimate and its state.

        The snapshot is built once per step (and after each command) and then shared.
        """
        if self._tel_cache is None:
            self._tel_cache = self._snapshot(self._est)
        return self._tel_cache

    def ground_truth(self) -> VehicleTelemetry:
        """The same snapshot from the true state (for the camera, metrics and tests)."""
        if self._truth_cache is None:
            v = self.vehicle  # the estimate is the truth (the vehicle) while exact: shared
            self._truth_cache = self.telemetry() if self._est is v else self._snapshot(v)
        return self._truth_cache

    # ----------------------------------------------------------------- transitions
    def _update_landed(self, t_s: float, target: Vec3 | None) -> None:
        v = self.vehicle
        landed = self._landed
        if landed is _ON_GROUND:
            if target is not None and v.d_m < -LIFTOFF_HEIGHT_M:
                self._landed = _IN_AIR
                self._auto_disarm.flew_since_arm = True
            return
        if landed is _TAKEOFF:
            if not self._armed:
                self._landed = _IN_AIR
            else:
                if v.d_m < -LIFTOFF_HEIGHT_M:
                    self._auto_disarm.flew_since_arm = True
                if self._setpoints.climbed(self._est.d_m):
                    self._take_off_done(t_s)
                return
        self._landed = _LANDING if self._mode is _LAND else _IN_AIR
        if self._touchdown.landed(t_s, v, target):
            self._landed = _ON_GROUND
            self._auto_disarm.landed(t_s)
            self._say(t_s, Severity.INFO, "Landing detected")

    def _take_off_done(self, t_s: float) -> None:
        sp = self._setpoints
        n, e, d_goal = sp.takeoff
        self._landed = LandedState.IN_AIR
        if self.rules.takeoff_in_offboard:
            sp.offboard_at((n, e, d_goal), sp.yaw)
        else:
            self._mode = FlightMode.HOLD
            sp.hold = (n, e, d_goal)
        self._say(t_s, Severity.INFO, f"Takeoff complete at {-d_goal:.2f} m")

    def _leave_takeoff(self) -> None:
        """A mode change interrupts a climb: the vehicle is just flying (or still on the floor)."""
        if self._landed == LandedState.TAKEOFF:
            on_floor = self.vehicle.d_m > -LIFTOFF_HEIGHT_M
            self._landed = LandedState.ON_GROUND if on_floor else LandedState.IN_AIR

    def _enter_hold(self) -> None:
        self._leave_takeoff()
        self._setpoints.hold_here(self._est, self._current_yaw())
        self._mode = FlightMode.HOLD

    def _enter_land(self) -> None:
        self._leave_takeoff()
        self._setpoints.land_here(self._est, self._current_yaw())
        self._mode, self.precision = FlightMode.LAND, False
        if self._landed == LandedState.IN_AIR:
            self._landed = LandedState.LANDING

    def _offboard_lost(self, t_s: float) -> None:
        land = self.rules.offboard_loss_action == FlightMode.LAND
        self.failsafe(t_s, "offboard setpoints lost", self._stream.loss_text(t_s), land)

    def failsafe(self, t_s: float, reason: str, text: str, land: bool) -> None:
        """A failsafe fires: say ``text``, then land (``land``) or hold where the vehicle is."""
        self._failsafe = reason
        self._say(t_s, Severity.CRITICAL, text)
        self._enter_land() if land else self._enter_hold()

    def shift_estimate(self, north_m: float) -> None:
        """The estimate jumps ``north_m`` north and stays offset (an estimator reset)."""
        self._estimator.offset_north_m += north_m
        self._est = self._estimator.update(self.vehicle)
        self._tel_cache = self._truth_cache = None

    def _disarm(self, t_s: float, text: str, severity: Severity) -> None:
        self._armed = False
        self._auto_disarm.stop()
        self._leave_takeoff()
        self._say(t_s, severity, text)

    # ----------------------------------------------------------------- helpers
    def _current_yaw(self) -> float:
        e = self._est
        return yaw_from_quaternion(e.qw, e.qx, e.qy, e.qz)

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
        self._events.say(t_s, severity, text)

    def _snapshot(self, s: KinematicState) -> VehicleTelemetry:
        qw, qx, qy, qz = s.qw, s.qx, s.qy, s.qz
        terms = attitude_terms(qw, qx, qy, qz, self._target_yaw)
        if s is self._est:
            self._attitude, self._attitude_yaw = terms, self._target_yaw
        roll, pitch, yaw, _, _, _, _ = terms
        v = self.vehicle
        # all fields in order, by tuple.__new__: half the time of the type's own __new__
        return _new(VehicleTelemetry, (
            self._t_s, (s.n_m, s.e_m, s.d_m), (s.vn_m_s, s.ve_m_s, s.vd_m_s), roll, pitch, yaw,
            (qw, qx, qy, qz), (s.p_rad_s, s.q_rad_s, s.r_rad_s), (v.t1, v.t2, v.t3, v.t4),
            self._landed, self._armed, self._mode, self._failsafe, self._target,
            self._target_yaw))
