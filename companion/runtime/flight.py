"""The real-time mission's loop from take-off to the ground: the phases, and trouble on the way."""

from __future__ import annotations

import enum
import logging
from collections.abc import Callable

from companion.adapters.vehicle_link import CommandRefused, LinkError, LinkLost, OffboardRejected
from companion.core.types import Decision, MissionState, Telemetry
from companion.runtime.background import BackgroundCommand
from companion.runtime.context import FlightContext
from companion.runtime.outcome import ExitCode, Outcome
from companion.runtime.precision import PrecisionLanding

log = logging.getLogger(__name__)

_STALL_S = 0.1  # a planner loop gap longer than this is a stall of this process (ours)



def try_command(action: Callable[[], None]) -> None:
    """Run a link command whose failure is only worth a warning."""
    try:
        action()
    except LinkError as exc:
        log.warning("%s", exc)

class _Phase(enum.Enum):
    TAKING_OFF = 1
    PRESTREAM = 2  # streaming setpoints before the offboard request
    OFFBOARD = 3
    LANDING = 4


class Flight:
    """The loop from take-off to the ground; one per mission."""

    def __init__(self, context: FlightContext) -> None:
        self.link = context.link
        self.pilot = context.pilot
        self.source = context.source
        self.streamer = context.streamer
        self.clock = context.clock
        self.params = context.params
        self.runtime = context.runtime
        self.status = context.status
        self.takeoff_s = context.takeoff_s
        self.phase = _Phase.TAKING_OFF
        self.phase_start_s = self.takeoff_s
        self.last_seq = 0
        self.seen_interrupts = 0
        self.landing_for: tuple[ExitCode, str] | None = None  # why the landing was commanded
        self.landed_since: float | None = None
        self.touchdown: tuple[float, float, float] | None = None  # t, north, east
        self.land_retry_s: float | None = None
        self.land_refused_s: float | None = None  # when the land command was first refused
        self.frame_error_logged = False
        self.last_tick_s: float | None = None
        self.grace_until_s = -1.0  # after a stall of this process: let the link catch up
        self.stale_since_s: float | None = None  # position telemetry late since (clock s)
        self.precision = PrecisionLanding(self.link, self.pilot, self.runtime,
                                          self.params.algorithm)
        self.offboard_request: BackgroundCommand | None = None  # the switch, while it waits

    def fly(self) -> Outcome:
        """Tick every planner period, and at once when a frame arrives (off the schedule)."""
        period = self.params.planner.period_s
        next_s = self.clock.now()
        on_frame = False
        while True:
            outcome = self._tick(self.clock.now())
            if outcome is not None:
                return outcome
            if not on_frame:
                next_s += period
            now = self.clock.now()
            if next_s < now - period:
                next_s = now  # late (a blocking command): keep stepping on the clock
            on_frame = self._wait(next_s - now)

    def _wait(self, seconds: float) -> bool:
        """Sleep ``seconds``, or less if a new frame arrives first (then True). A late tick
        (``seconds`` <= 0) is a scheduled one, even with a frame waiting."""
        return self.source.wait_newer(self.last_seq, seconds) and seconds > 0

    def _outcome(self, code: ExitCode, message: str) -> Outcome:
        if self.touchdown is None:
            return self.status.outcome(code, message)
        touchdown_s, north, east = self.touchdown
        return self.status.outcome(code, message, touchdown_ne_m=(north, east),
                                   mission_time_s=touchdown_s - self.takeoff_s)

    def _enter(self, phase: _Phase, now: float) -> None:
        log.info("phase %s -> %s", self.phase.name, phase.name)
        self.phase, self.phase_start_s = phase, now

    def _tick(self, now: float) -> Outcome | None:
        if self.last_tick_s is not None and now - self.last_tick_s > _STALL_S:
            # This process was not scheduled (or stopped): the link's receive thread has
            # buffered messages to catch up on before their ages mean anything.
            log.warning("companion loop stalled for %.2f s", now - self.last_tick_s)
            self.grace_until_s = now + self.runtime.telemetry_timeout_s
        self.last_tick_s = now
        grace = now < self.grace_until_s
        try:
            if not grace:
                self.link.ensure_alive()
        except LinkLost as exc:
            self.streamer.stop()
            before = (f" (before it: {self.landing_for[1]}; landing was asked)"
                      if self.landing_for else "")
            return self._outcome(ExitCode.LINK_LOST, f"{exc}{before}; the autopilot's own "
                                 "link-loss failsafe is in charge")
        if self.status.interrupts > self.seen_interrupts:
            self.seen_interrupts = self.status.interrupts
            outcome = self._on_interrupt(now)
            if outcome is not None:
                return outcome
        frame = self.source.latest()
        new_frame_s = None
        if frame is not None and frame.seq != self.last_seq:
            self.last_seq = frame.seq
            try:
                self.pilot.on_frame(frame.t_s - self.takeoff_s, frame.rgb)
                self.status.frames += 1
                new_frame_s = frame.t_s
            except ValueError as exc:  # FrameError: a frame of another size or kind
                if not self.frame_error_logged:
                    log.error("frame rejected by the IPS: %s", exc)
                    self.frame_error_logged = True
        sample = self.link.telemetry()
        if sample is None or (not grace
                              and now - sample.t_s > self.runtime.telemetry_timeout_s):
            if self.phase is _Phase.LANDING:
                return self._landing(now, None)
            # PX4's 1 Hz heartbeat may show a failsafe's mode after its position stopped
            if (self.phase is _Phase.OFFBOARD and not self.precision.asking
                    and not self.link.in_offboard()):
                return self._left_offboard()
            if sample is not None and now - sample.t_s <= self.runtime.telemetry_lost_s:
                self._hold_while_stale(now - sample.t_s)
                return None
            age = "never" if sample is None else f"{now - sample.t_s:.1f} s ago"
            return self._trouble(now, ExitCode.LINK_LOST,
                                 f"position telemetry stopped (last sample {age})")
        if self.stale_since_s is not None:
            log.info("position telemetry back after %.1f s", now - self.stale_since_s)
            self.stale_since_s = None
        tel = sample.telemetry
        decision = self.pilot.step(now - self.takeoff_s, tel)
        if decision.state is not self.status.state:
            log.info("mission %s -> %s%s", self.status.state.name if self.status.state else "-",
                     decision.state.name, f" ({decision.reason})" if decision.reason else "")
            self.status.state = decision.state
        if new_frame_s is not None:
            self.precision.on_frame(tel)
        drift = self.precision.drifted(tel)
        if drift is not None:
            return self._stop_drift(drift)
        if self.phase is _Phase.LANDING:
            return self._landing(now, tel)
        if (self.phase is _Phase.OFFBOARD and not self.precision.asking
                and not self.link.in_offboard()):
            return self._left_offboard()
        if decision.land:
            code, message = self._why_landing(decision)
            handed = self.precision.hand_over(decision) if self.phase is _Phase.OFFBOARD else False
            if handed is None:  # asked: the stream holds the last setpoint meanwhile
                return None
            if handed:
                self.streamer.stop()
                self.landing_for = (code, f"{message} (the autopilot's precision landing)")
                self._enter(_Phase.LANDING, now)
                return None
            return self._land(now, code, message)
        if now - self.takeoff_s > self.runtime.max_time_s:
            return self._trouble(now, ExitCode.TIMEOUT,
                                 f"mission took longer than {self.runtime.max_time_s:.0f} s")
        # Off-schedule sends only once in offboard: before it, the autopilot judges the steady
        # stream alone (PX4 wants > 2 Hz of it before it accepts OFFBOARD).
        following = self.phase is _Phase.OFFBOARD
        self.streamer.update(decision.setpoint, new_frame_s if following else None)
        if self.phase is _Phase.TAKING_OFF:
            return self._taking_off(now, tel)
        first_s = self.streamer.first_sent_s
        if (self.phase is _Phase.PRESTREAM and first_s is not None
                and now - first_s >= self.runtime.offboard_prestream_s):
            return self._start_offboard(now)
        return None

    def _hold_while_stale(self, age_s: float) -> None:
        """Position telemetry is late but not yet lost: hold where the vehicle last was (the
        core is not stepped on stale telemetry) until it is back or telemetry_lost_s passed."""
        if self.stale_since_s is None:
            self.stale_since_s = self.clock.now() - age_s
            log.warning("position telemetry %.1f s old: holding where the vehicle was (the link "
                        "counts as lost after %.1f s)", age_s, self.runtime.telemetry_lost_s)
            hold = self.pilot.hold_setpoint()
            if hold is not None and self.streamer.first_sent_s is not None:
                self.streamer.update(hold)

    def _taking_off(self, now: float, tel: Telemetry) -> Outcome | None:
        if tel.height_m >= self.runtime.takeoff_altitude_m - self.runtime.takeoff_done_margin_m:
            log.info("take-off done at %.2f m; streaming setpoints at %.0f Hz", tel.height_m,
                     self.runtime.setpoint_rate_hz)
            self.streamer.start()
            self._enter(_Phase.PRESTREAM, now)
        elif not self.link.armed and now - self.takeoff_s > 1.0:
            return self._outcome(ExitCode.COMMAND_REFUSED, "the vehicle disarmed during "
                                 f"take-off (mode {self.link.flight_mode}){self._said()}")
        elif now - self.takeoff_s > self.runtime.takeoff_timeout_s:
            runtime = self.runtime
            return self._trouble(now, ExitCode.COMMAND_REFUSED,
                                 f"take-off did not reach {runtime.takeoff_altitude_m:.2f} m in "
                                 f"{runtime.takeoff_timeout_s:.0f} s (height "
                                 f"{tel.height_m:.2f} m, mode {self.link.flight_mode})")
        return None

    def _start_offboard(self, now: float) -> Outcome | None:
        """Ask for offboard control on a thread of its own and enter it once the autopilot shows
        it: meanwhile the loop keeps stepping the pilot and the stream keeps its pace."""
        if self.offboard_request is None:  # its answer is looked at from the next tick on
            self.offboard_request = BackgroundCommand("offboard", self.link.start_offboard)
            return None
        if not self.offboard_request.done():
            return None
        request, self.offboard_request = self.offboard_request, None
        try:
            request.result()
        except OffboardRejected as exc:
            return self._trouble(now, ExitCode.OFFBOARD_REJECTED, str(exc))
        except LinkLost as exc:
            return self._outcome(ExitCode.LINK_LOST, str(exc))
        log.info("offboard control (mode %s)", self.link.flight_mode)
        self._enter(_Phase.OFFBOARD, now)
        return None

    def _left_offboard(self) -> Outcome:
        """The autopilot took the vehicle (a pilot's switch, a failsafe): let go, and say why
        once its explanation has had time to arrive (a STATUSTEXT, or the position going
        stale, trails the mode in the heartbeat)."""
        self.streamer.stop()
        timeout = self.runtime.telemetry_timeout_s
        self.clock.sleep(timeout + 0.1)
        mode, said = self.link.flight_mode, self._said()
        handed = f"; handed to the autopilot ({mode}): the companion stopped commanding"
        sample = self.link.telemetry()
        if sample is None or self.clock.now() - sample.t_s > timeout:
            return self._outcome(ExitCode.LINK_LOST, "position telemetry stopped (no position "
                                 f"estimate) and the vehicle left offboard control{said}{handed}")
        texts = self.link.recent_statustexts(since_s=self.clock.now() - 5.0)
        battery = any("battery" in t.lower() for t in texts)
        why = "; the autopilot's battery failsafe took over" if battery else ""
        return self._outcome(ExitCode.LEFT_OFFBOARD, "the vehicle left offboard control (now "
                             f"{mode}){why}{said}{handed}")

    def _said(self) -> str:
        texts = self.link.recent_statustexts(since_s=self.clock.now() - 5.0)
        return f"; autopilot says: {texts[-1]!r}" if texts else ""

    def _why_landing(self, decision: Decision) -> tuple[ExitCode, str]:
        if decision.state is not MissionState.SAFE_LANDING:
            if decision.reason:  # the one landing of the mission with a reason
                return ExitCode.NOT_CENTRED, f"{decision.reason}; landed near the marker"
            return ExitCode.OK, "landed on the marker"
        if self.pilot.safety_fault is not None:
            return ExitCode.SAFETY, f"{decision.reason}; landed off the marker"
        code = ExitCode.FRAMES_STOPPED if self.pilot.frames_stopped else ExitCode.LINE_LOST
        return code, f"{decision.reason or 'vision lost'}; landed off the marker"

    def _trouble(self, now: float, code: ExitCode, message: str) -> Outcome | None:
        """Land because of ``message``; the mission ends once the vehicle is down."""
        log.error("%s: landing", message)
        return self._land(now, code, message)

    def _land(self, now: float, code: ExitCode, message: str) -> Outcome | None:
        self.landing_for = self.landing_for or (code, message)
        try:
            self.link.land()
        except CommandRefused as exc:
            self.land_refused_s = now if self.land_refused_s is None else self.land_refused_s
            if now - self.land_refused_s >= self.runtime.land_refused_give_up_s:
                return self._land_given_up(exc)
            log.error("%s; holding position and asking again in 2 s", exc)
            hold = self.pilot.hold_setpoint()
            if hold is not None:
                self.streamer.update(hold)
            self.streamer.start()
            self.land_retry_s = self.clock.now() + 2.0  # after the refusal: an unanswered
            # command blocks for seconds, and the loop must run (and check the link) between
        except LinkLost as exc:
            return self._outcome(ExitCode.LINK_LOST, f"{message}; then {exc}")
        else:
            self.streamer.stop()
            self.land_retry_s = None
        if self.phase is not _Phase.LANDING:
            self._enter(_Phase.LANDING, now)
        return None

    def _stop_drift(self, why: str) -> Outcome:
        """The autopilot's precision landing drifted off the marker: stop it in its hold."""
        log.error("%s: holding", why)
        try:
            self.link.hold()
            then = f"the vehicle is left holding in {self.link.flight_mode}"
        except LinkError as exc:
            then = f"hold refused ({exc}): the autopilot's landing goes on"
        return self._outcome(ExitCode.SAFETY, f"{why}; {then}; handed to the autopilot: land "
                             "it from the ground station")

    def _land_given_up(self, exc: CommandRefused) -> Outcome:
        """Landing refused for ``land_refused_give_up_s``: leave the vehicle holding under the
        autopilot (its hold mode, or, if that is refused too, its last setpoint)."""
        code, message = self.landing_for or (ExitCode.OK, "")
        why = "centred on the marker" if code is ExitCode.OK else message
        try:
            self.link.hold()
            then = f"the vehicle is left holding in {self.link.flight_mode}"
        except LinkError as hold_exc:
            then = (f"hold refused too ({hold_exc}): the vehicle is left on its last setpoint, "
                    "to the autopilot's setpoint-loss failsafe")
        self.streamer.stop()
        return self._outcome(ExitCode.COMMAND_REFUSED, f"{why}, but landing was refused for "
                             f"{self.runtime.land_refused_give_up_s:.0f} s ({exc}); {then}; "
                             "handed to the autopilot: land it from the ground station")

    def _landing(self, now: float, tel: Telemetry | None) -> Outcome | None:
        """Wait for touch-down and disarm; ``tel`` is None while position telemetry is stale."""
        code, message = self.landing_for or (ExitCode.OK, "landed")
        if self.land_retry_s is not None and now >= self.land_retry_s:
            return self._land(now, code, message)
        if tel is None:
            if not self.link.armed:
                return self._outcome(code, message)
        elif tel.landed:
            if self.landed_since is None:
                self.landed_since = now
                self.touchdown = (now, tel.position_ned_m[0], tel.position_ned_m[1])
                log.info("touch-down at N %.3f E %.3f", *self.touchdown[1:])
            if not self.link.armed:
                return self._outcome(code, message)
            if now - self.landed_since >= self.runtime.disarm_after_landed_s:
                try_command(self.link.disarm)
                self.landed_since = now  # ask again after another interval
        else:
            self.landed_since = None
        if now - self.phase_start_s > self.runtime.land_timeout_s:
            return self._outcome(code, f"{message}; touch-down and disarm not confirmed "
                                 f"within {self.runtime.land_timeout_s:.0f} s (mode "
                                 f"{self.link.flight_mode})")
        return None

    def _on_interrupt(self, now: float) -> Outcome | None:
        if self.phase is _Phase.LANDING:
            if self.seen_interrupts >= 2:
                return self._outcome(ExitCode.INTERRUPTED, "interrupted again while landing; "
                                     "the autopilot continues its landing")
            log.warning("Ctrl-C while landing: waiting for touch-down (Ctrl-C again to leave)")
            return None
        if self.runtime.on_interrupt == "hold":
            try:
                self.link.hold()
            except LinkError as exc:
                log.error("hold refused (%s): landing instead", exc)
                return self._land(now, ExitCode.INTERRUPTED, "interrupted (Ctrl-C); hold "
                                  "refused, so landed")
            self.streamer.stop()
            sample = self.link.telemetry()
            where = ""
            if sample is not None:
                north, east, _ = sample.telemetry.position_ned_m
                where = (f" at N {north:+.2f} E {east:+.2f}, {sample.telemetry.height_m:.2f} m "
                         "up")
            return self._outcome(ExitCode.INTERRUPTED, f"interrupted (Ctrl-C): vehicle left "
                                 f"holding{where} in {self.link.flight_mode}")
        log.warning("Ctrl-C: landing (--on-interrupt land)")
        return self._land(now, ExitCode.INTERRUPTED, "interrupted (Ctrl-C); landed")

