"""The simulated autopilot: arming, modes, take-off, landing, failsafes, on an injected clock.

Every method takes the time ``t_s`` from the caller (wall clock in real time, simulated clock in
lockstep runs); nothing here reads a clock or sleeps, so one seed gives one trajectory, bit for
bit. The MAVLink personas (PX4, ArduPilot Copter) only translate messages to and from this class;
:class:`~simbridge.autopilot.rules.AutopilotRules` holds where the two stacks differ
(MAVLINK.md). The state and transitions under the commands are in
:mod:`simbridge.autopilot.core`.
"""

from __future__ import annotations

import math

from simbridge.autopilot.core import AutopilotCore
from simbridge.autopilot.modes import CommandResult, FlightMode, LandedState, Severity
from simbridge.autopilot.rules import AutopilotError
from simbridge.autopilot.telemetry import AutopilotEvent, VehicleTelemetry

_IDLE = (0.0, 0.0, 0.0, 0.0)


class Autopilot(AutopilotCore):
    """Vehicle + controller + flight-mode rules, stepped at a fixed physics rate (constructor:
    :class:`~simbridge.autopilot.core.AutopilotCore`)."""

    # ----------------------------------------------------------------- properties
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
        return tuple(self._events)

    def pop_events(self) -> list[AutopilotEvent]:
        """Pending human messages, oldest first; empties the queue."""
        out, self._events = self._events, []
        return out

    def steps_per_period(self, period_s: float) -> int:
        """Physics steps in ``period_s``; raises if the period is not a whole number of steps."""
        steps = round(period_s * self.physics_rate_hz)
        if steps < 1 or abs(steps - period_s * self.physics_rate_hz) > 1e-6:
            raise AutopilotError(
                f"period {period_s} s is not a whole number of {self.physics_rate_hz} Hz physics "
                f"steps; use a multiple of {self.dt_s} s"
            )
        return steps

    # ----------------------------------------------------------------- commands
    def arm(self, t_s: float) -> CommandResult:
        """Arm the motors (only on the floor); the pre-flight auto-disarm timer starts."""
        if self._armed:
            return self._accept()
        if self._landed != LandedState.ON_GROUND:
            return self._refuse(t_s, CommandResult.DENIED, "Arming denied: vehicle is not landed")
        self._armed = True
        self._flew_since_arm = False
        self._idle_since = t_s
        self._say(t_s, Severity.INFO, "Armed")
        return self._accept()

    def disarm(self, t_s: float, force: bool = False) -> CommandResult:
        """Stop the motors; in the air only with ``force`` (the vehicle then falls)."""
        if not self._armed:
            return self._accept()
        if self._landed != LandedState.ON_GROUND and not force:
            return self._refuse(
                t_s,
                CommandResult.DENIED,
                "Disarming denied: not landed (land first, or force-disarm to cut the motors)",
            )
        if self._landed == LandedState.ON_GROUND:
            self._disarm(t_s, "Disarmed", Severity.INFO)
        else:
            self._disarm(t_s, "Disarmed in flight (forced): motors stopped", Severity.CRITICAL)
        return self._accept()

    def takeoff(self, t_s: float, altitude_m: float | None = None) -> CommandResult:
        """Climb to ``altitude_m`` above the floor (None/NaN: the rules' take-off altitude)."""
        r = self.rules
        alt = r.takeoff_altitude_m if altitude_m is None or math.isnan(altitude_m) else altitude_m
        if not self._armed:
            return self._refuse(t_s, r.takeoff_refusal, "Takeoff denied: arm the vehicle first")
        if self._landed != LandedState.ON_GROUND:
            return self._refuse(t_s, r.takeoff_refusal, "Takeoff denied: already flying")
        if r.takeoff_in_offboard and self._mode != FlightMode.OFFBOARD:
            return self._refuse(
                t_s,
                r.takeoff_refusal,
                "Takeoff denied: switch to GUIDED (offboard) mode first",
            )
        if not (math.isfinite(alt) and 0.1 <= alt <= 10.0):
            return self._refuse(
                t_s,
                r.takeoff_refusal,
                f"Takeoff denied: altitude {alt} m must be 0.1..10 m above the floor",
            )
        est = self._est
        self._takeoff_sp = (est.n_m, est.e_m, -alt)
        self._climb_d = min(0.0, self.vehicle.d_m)
        self._yaw_sp = self._current_yaw()
        self._landed = LandedState.TAKEOFF
        if not r.takeoff_in_offboard:
            self._mode = FlightMode.TAKEOFF
        self._say(t_s, Severity.INFO, f"Takeoff to {alt:.2f} m")
        return self._accept(clear_failsafe=True)

    def land(self, t_s: float) -> CommandResult:
        """Descend at the rules' land speed, holding the current north/east."""
        self._enter_land(t_s)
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
        if self.rules.offboard_requires_stream and not self._stream_ok(t_s):
            r = self.rules
            return self._refuse(
                t_s,
                CommandResult.TEMPORARILY_REJECTED,
                f"Offboard refused: stream position setpoints at > {r.offboard_stream_rate_hz:g} "
                f"Hz for {r.offboard_stream_window_s:g} s before switching "
                f"(got {len(self._sp_times)} in the last {r.offboard_stream_window_s:g} s)",
            )
        self._leave_takeoff()
        if not self.rules.offboard_uses_streamed_target:
            est = self._est
            self._offboard_sp = (est.n_m, est.e_m, min(0.0, est.d_m))
            self._offboard_yaw = self._current_yaw()
        self._mode = FlightMode.OFFBOARD
        return self._accept(clear_failsafe=True)

    def set_position_target(
        self,
        t_s: float,
        north_m: float,
        east_m: float,
        down_m: float,
        yaw_rad: float | None = None,
    ) -> bool:
        """An OFFBOARD target (NED, yaw None/NaN: keep). Counts as proof of life in any mode.

        Returns False when the target is not finite (it is dropped, with a warning event).
        """
        if not (math.isfinite(north_m) and math.isfinite(east_m) and math.isfinite(down_m)):
            self._say(t_s, Severity.WARNING, "Position target with NaN/inf dropped")
            return False
        self._sp_times.append(t_s)
        self._last_sp_t = t_s
        self._prune_stream(t_s)
        if not self.rules.offboard_uses_streamed_target and self._mode != FlightMode.OFFBOARD:
            return True  # ArduPilot: ignored outside GUIDED
        if self.rules.takeoff_in_offboard and self._landed == LandedState.TAKEOFF:
            return True  # ArduPilot: the guided take-off finishes first
        self._offboard_sp = (float(north_m), float(east_m), float(down_m))
        if yaw_rad is not None and math.isfinite(yaw_rad):
            self._offboard_yaw = float(yaw_rad)
        return True

    # ----------------------------------------------------------------- stepping
    def step(self, t_s: float) -> None:
        """Advance one fixed physics step (``dt_s``). ``t_s`` stamps the step on the caller's
        clock (non-decreasing); the rules' timers (failsafe, land detection, auto-disarm) use it."""
        if t_s < self._t_s:
            raise AutopilotError(f"step at t_s={t_s} is before the last step at {self._t_s}")
        self._t_s = t_s
        r = self.rules
        if (
            self._mode == FlightMode.OFFBOARD
            and self._armed
            and r.offboard_loss_timeout_s is not None
            and (self._last_sp_t is None or t_s - self._last_sp_t > r.offboard_loss_timeout_s)
        ):
            self._offboard_lost(t_s)
        self._tel_cache = self._truth_cache = None
        target = self._current_target()
        yaw = self._target_yaw()
        if target is not None:
            cmd = self.controller.update(self.dt_s, self._est, target, yaw)
        else:
            cmd = _IDLE
            self.controller.reset()
        self._target = target
        self._target_yaw_applied = yaw
        self.vehicle.step(self.dt_s, cmd)
        self._update_estimate()
        self._update_landed(t_s, target)
        self._auto_disarm(t_s, target is None)

    def telemetry(self) -> VehicleTelemetry:
        """What the autopilot reports: its (possibly noisy) estimate and its state.

        The snapshot is built once per step (and after each command) and then shared.
        """
        if self._tel_cache is None:
            e = self._est
            self._tel_cache = self._snapshot(
                (e.n_m, e.e_m, e.d_m),
                (e.vn_m_s, e.ve_m_s, e.vd_m_s),
                (e.qw, e.qx, e.qy, e.qz),
                (e.p_rad_s, e.q_rad_s, e.r_rad_s),
            )
        return self._tel_cache

    def ground_truth(self) -> VehicleTelemetry:
        """The same snapshot from the true state (for the camera, metrics and tests)."""
        if self._truth_cache is None:
            v = self.vehicle
            self._truth_cache = self._snapshot(
                v.position_ned_m, v.velocity_ned_m_s, v.quaternion, v.body_rates_rad_s
            )
        return self._truth_cache
