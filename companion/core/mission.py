"""The mission state machine (paper Fig. 4), with a safe state when vision fails.

    TAKEOFF --(hovering and Flag_VTP)--> FOLLOWING --(no VTP, Flag_marker)--> END_MARKER
    --(marker centred)--> LANDING --(landed)--> LANDED

The paper latches its states. Redline adds one way out of each vision state: when the line is
lost with no marker in view, or frames stop arriving (or the camera froze: the same frame while
the vehicle moves, :mod:`companion.core.freeze`), the vehicle HOLDs where it is; the line or
the marker coming back resumes the mission, and after ``lost_hold_s`` it lands (SAFE_LANDING).
The hold time counts from the first loss until the mission has run ``recovered_s`` without
one, so a vehicle that loses and re-finds the line's end over and over still lands. A take-off
that reaches the hover height but sees no line within ``line_search_s`` lands (SAFE_LANDING).
A pilot that searches for a lost line (Redline's tracker climbs to widen its view) gives that
hold its own length, ``search_hold_s``; every other hold lasts ``lost_hold_s``. Such a pilot
sees only line not yet flown, so a line in view while it holds for a lost marker resumes
FOLLOWING: that marker was a blob beside the way on (docs/algorithm.md, 'Redline's trajectory').
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from companion.core.params import MissionParams, PlannerParams
from companion.core.types import MissionState, Telemetry

VISION_STATES = (MissionState.FOLLOWING, MissionState.END_MARKER, MissionState.HOLDING)
LINE_LOST_REASON = "line lost with no marker in view"
FROZEN_REASON = "camera froze (the same frame again and again while the vehicle moved)"
# What every update compares against, read once: a member read off its enum class costs about
# ten times a global on Python 3.11 (docs/design.md, "Two ways to fly the simulator").
_DESCENDING = (MissionState.LANDING, MissionState.SAFE_LANDING)
_LANDED, _TAKEOFF, _HOLDING = MissionState.LANDED, MissionState.TAKEOFF, MissionState.HOLDING


@dataclass(frozen=True)
class VisionFlags:
    """What the state machine needs of the newest IPS result."""

    flag_vtp: bool
    flag_marker: bool
    marker_error_px: tuple[float, float]


class MissionStateMachine:
    """Transitions only: the planner turns each state into a setpoint."""

    def __init__(
        self, mission: MissionParams, planner: PlannerParams,
        land_speed_max_m_s: float | None = None, search_hold_s: float | None = None,
    ) -> None:
        self._mission = mission
        self._planner = planner
        self._land_speed_max_m_s = land_speed_max_m_s  # None: land once centred (the paper)
        self._search_hold_s = search_hold_s  # a lost line's hold (a search); None: lost_hold_s
        self.state = MissionState.TAKEOFF
        self.entered_s = 0.0
        self.reason: str | None = None
        self.fault: str | None = None  # the safety fault that holds or lands the vehicle, if any
        self.frames_stopped = False  # frames stale or frozen at the latest update in flight
        self._held_from = MissionState.TAKEOFF  # the state HOLDING resumes
        self._lost_since_s: float | None = None  # first loss of the current run of losses
        self._centring_since_s: float | None = None  # first entry into END_MARKER
        self._hovering_since_s: float | None = None  # first step at the hover height, TAKEOFF

    def _enter(self, t_s: float, state: MissionState, reason: str | None = None) -> None:
        if state is MissionState.HOLDING:
            self._held_from = self.state
            if self._lost_since_s is None:
                self._lost_since_s = t_s
        elif state in (MissionState.FOLLOWING, MissionState.END_MARKER):
            self.fault = None  # resumed: whatever held the vehicle has cleared
            if state is MissionState.END_MARKER and self._centring_since_s is None:
                self._centring_since_s = t_s
        self.state, self.entered_s, self.reason = state, t_s, reason

    def update(
        self,
        t_s: float,
        telemetry: Telemetry,
        vision: VisionFlags | None,
        last_frame_s: float | None,
        fault: str | None = None,
        frozen: bool = False,
    ) -> MissionState:
        """Advance with the newest telemetry and, when a new frame came in, its flags.

        ``fault`` says why the safety envelope refused this step's telemetry or setpoint: the
        mission holds (from take-off too) and lands after ``lost_hold_s`` unless it clears.
        ``frozen``: the camera froze; that counts as frames stopped, at once.
        """
        m = self._mission
        s = self.state
        if s in _DESCENDING:
            if telemetry.landed:
                self._enter(t_s, MissionState.LANDED, self.reason)
            return self.state
        if s is _LANDED:
            return s
        hovering = m.hover_band_m[0] <= telemetry.height_m <= m.hover_band_m[1]
        frames_stale = frozen or last_frame_s is None or t_s - last_frame_s > m.frame_timeout_s
        self.frames_stopped = frames_stale
        if fault is not None:
            self.fault = fault
            if s is not MissionState.HOLDING:
                self._enter(t_s, MissionState.HOLDING, fault)
        elif frames_stale and (s in VISION_STATES or (s is MissionState.TAKEOFF and hovering)):
            if s is not MissionState.HOLDING:
                self._enter(t_s, MissionState.HOLDING,
                            FROZEN_REASON if frozen else "camera frames stopped")
        elif vision is not None:
            self._on_vision(t_s, vision, hovering, telemetry)
        if self.state is _TAKEOFF and hovering:
            if self._hovering_since_s is None:
                self._hovering_since_s = t_s
            if t_s - self._hovering_since_s >= m.line_search_s:
                self._enter(t_s, MissionState.SAFE_LANDING, f"no line in view {m.line_search_s:g}"
                            " s after take-off; landing where it is")
        lost = self._lost_since_s
        if self.state is _HOLDING:
            assert lost is not None
            hold_s = m.lost_hold_s
            if self.searching and self._search_hold_s is not None:
                hold_s = max(hold_s, self._search_hold_s)
            if t_s - lost >= hold_s:
                reason = f"{self.reason}; landing after the hold"
                self._enter(t_s, MissionState.SAFE_LANDING, reason)
        elif lost is not None and t_s - self.entered_s >= m.recovered_s:
            self._lost_since_s = None
        return self.state

    @property
    def searching(self) -> bool:
        """HOLDING because the line was lost with no marker in view (no fault, frames coming):
        the hold in which the pilot may look for the line."""
        return (self.state is _HOLDING and self.reason == LINE_LOST_REASON
                and self.fault is None and not self.frames_stopped)

    def abort(self, t_s: float, reason: str) -> None:
        """Land now, whatever the state (unless already landing), saying why."""
        if self.state not in (MissionState.LANDING, MissionState.SAFE_LANDING,
                              MissionState.LANDED):
            self._enter(t_s, MissionState.SAFE_LANDING, reason)
            self.fault = reason

    def _on_vision(self, t_s: float, v: VisionFlags, hovering: bool, tel: Telemetry) -> None:
        s = self.state
        centred = v.flag_marker and math.hypot(*v.marker_error_px) <= self._planner.centred_px
        if centred and self._land_speed_max_m_s is not None:
            centred = math.hypot(*tel.velocity_ned_m_s[:2]) <= self._land_speed_max_m_s
        if s is MissionState.TAKEOFF:
            if hovering and v.flag_vtp:
                self._enter(t_s, MissionState.FOLLOWING)
        elif s is MissionState.FOLLOWING:
            if not v.flag_vtp:
                if v.flag_marker:
                    self._enter(t_s, MissionState.END_MARKER)
                else:
                    self._enter(t_s, MissionState.HOLDING, LINE_LOST_REASON)
        elif s is MissionState.END_MARKER:
            since = self._centring_since_s
            if centred:
                self._enter(t_s, MissionState.LANDING)
            elif since is not None and t_s - since >= self._mission.centring_timeout_s:
                self._enter(t_s, MissionState.LANDING, "marker not centred within "
                            f"{self._mission.centring_timeout_s:g} s: landing where it is")
            elif not v.flag_marker:
                self._enter(t_s, MissionState.HOLDING, "marker lost")
        elif s is MissionState.HOLDING:
            if v.flag_marker and (not v.flag_vtp or self._held_from is MissionState.END_MARKER):
                self._enter(t_s, MissionState.END_MARKER)
            elif v.flag_vtp and (self._held_from is not MissionState.END_MARKER
                                 or self._search_hold_s is not None):
                self._enter(t_s, MissionState.FOLLOWING)
