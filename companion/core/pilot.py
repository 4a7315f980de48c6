"""The companion core: IPS on every frame, planner and state machine every planner period.

A :class:`Pilot` is pure: it reads no clock and does no I/O. Feed it frames with
:meth:`Pilot.on_frame` and telemetry with :meth:`Pilot.step`; each step returns a
:class:`Decision`. The same inputs always give the same decisions, which is what makes
lockstep simulation and replay exact.

Every step passes the safety envelope (:mod:`companion.core.envelope`): refused telemetry is
not acted on (the pilot holds on the last admitted sample), and every setpoint is kept inside
the fence around the take-off point; either fault holds, then lands after ``lost_hold_s``. A
position estimate that jumped lands at once. A frozen camera's repeats
(:mod:`companion.core.freeze`) are not acted on: frames stopped. With the ``hough`` preset the
peer baseline (:mod:`companion.core.hough`) takes the place of the IPS and the planner; the
mission, the envelope and the holds stay.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from companion.core.carrot import CarrotFollower
from companion.core.envelope import SafetyEnvelope
from companion.core.freeze import FreezeDetector
from companion.core.hough import HoughFollower
from companion.core.ips import ImageProcessor, IpsResult
from companion.core.kernel_set import Kernels
from companion.core.line_map import LineMap, PixelChain
from companion.core.mission import VISION_STATES, MissionStateMachine, VisionFlags
from companion.core.params import PilotParams
from companion.core.planner import DerivativeKick, FloorTargetApproach, lead_setpoint
from companion.core.tracking import PathTracker
from companion.core.types import Decision, MissionState, Setpoint, Telemetry

_MARKER_SEARCH_STATES = (*VISION_STATES, MissionState.LANDING)
# Read once, not off the enum every step (docs/design.md, "Two ways to fly the simulator").
_LANDING_STATES = (MissionState.LANDING, MissionState.SAFE_LANDING, MissionState.LANDED)
_FOLLOWING, _END_MARKER = MissionState.FOLLOWING, MissionState.END_MARKER
_new = tuple.__new__  # builds a named tuple from all its fields, without its own __new__


class CorePilot(Protocol):
    """The companion core's calls, as its drivers (the runtime, the recorder, replay, the
    lockstep harness) make them: :class:`Pilot`, or a wrapper of it."""

    @property
    def state(self) -> MissionState: ...

    def on_frame(self, t_s: float, frame_rgb: NDArray[np.uint8]) -> IpsResult: ...

    def step(self, t_s: float, telemetry: Telemetry) -> Decision: ...

    @property
    def safety_fault(self) -> str | None:
        """Why the safety envelope holds or lands the vehicle now, if it does."""
        ...

    @property
    def frames_stopped(self) -> bool:
        """Whether camera frames had stopped (or froze) when the mission last decided."""
        ...

    def hold_setpoint(self) -> Setpoint | None:
        """Where to hold now: the last admitted position, inside the fence (None: none yet)."""
        ...

    @property
    def marker_ne(self) -> tuple[float, float] | None:
        """The marker's floor position (north, east, m) in the newest frame, from the tracker's
        floor geometry; None without a tracker or with no marker in that frame."""
        ...


class PilotWrapper(ABC):
    """A :class:`CorePilot` that forwards every call to :attr:`pilot`: the interface of wrappers
    that watch the calls (the flight recorder, the live view) and override ``on_frame``/``step``."""

    @property
    @abstractmethod
    def pilot(self) -> CorePilot:
        """The pilot wrapped."""

    @property
    def state(self) -> MissionState:
        return self.pilot.state

    def on_frame(self, t_s: float, frame_rgb: NDArray[np.uint8]) -> IpsResult:
        return self.pilot.on_frame(t_s, frame_rgb)

    def step(self, t_s: float, telemetry: Telemetry) -> Decision:
        return self.pilot.step(t_s, telemetry)

    @property
    def safety_fault(self) -> str | None:
        return self.pilot.safety_fault

    @property
    def frames_stopped(self) -> bool:
        return self.pilot.frames_stopped

    def hold_setpoint(self) -> Setpoint | None:
        return self.pilot.hold_setpoint()

    @property
    def marker_ne(self) -> tuple[float, float] | None:
        return self.pilot.marker_ne


class Pilot:
    """IPS + path planner + mission state machine for one flight."""

    def __init__(self, params: PilotParams, width_px: int, height_px: int,
                 kernels: Kernels | None = None) -> None:
        """``kernels``: the core's kernel set (default: compiled; the decisions are the same)."""
        self.params = params
        self.ips = ImageProcessor(params.ips, width_px, height_px, kernels)
        self.tracker: PathTracker | None = None
        if params.algorithm == "redline":
            self.tracker = PathTracker(params.tracking, params.camera, self.ips)
        self.chain: PixelChain | None = None  # redline's trajectory: map the line, follow it
        self.carrot: CarrotFollower | None = None
        if params.trajectory.enabled:
            self.chain = PixelChain(params.trajectory, width_px, height_px, self.ips.kernels)
            self.carrot = CarrotFollower(params.trajectory)
        self.hough: HoughFollower | None = None  # the peer baseline replaces IPS and planner
        if params.algorithm == "hough":
            self.hough = HoughFollower(params.hough, params.camera, width_px, height_px)
        self.mission = MissionStateMachine(
            params.mission, params.planner,
            land_speed_max_m_s=self.tracker.params.land_speed_max_m_s if self.tracker else None,
            search_hold_s=self.tracker.params.search_hold_s if self.tracker else None,
        )
        self._telemetry: Telemetry | None = None  # the newest, for the tracker
        self._kick = DerivativeKick(params.planner)
        self._latest: IpsResult | None = None
        self._latest_s: float | None = None
        self._unseen = False  # a frame came in since the last step
        self._anchor: Setpoint | None = None  # where TAKEOFF, HOLDING and landing hold
        self._yaw_rad: float | None = None  # heading held (hough: the last one it commanded)
        self._marker_ne: tuple[float, float] | None = None  # tracker: the marker on the floor
        self._approach = FloorTargetApproach(params.tracking)
        # tracker: where a lost line is searched for, never above the fence
        self._search_height_m = min(params.tracking.search_height_m, params.safety.fence_height_m)
        self.envelope = SafetyEnvelope(params.safety)
        self.freeze = FreezeDetector(params.mission.frozen_motion_m)

    @property
    def state(self) -> MissionState:
        return self.mission.state

    def on_frame(self, t_s: float, frame_rgb: NDArray[np.uint8]) -> IpsResult:
        """Run the IPS on a frame captured at ``t_s``; the next :meth:`step` acts on it.

        Until the take-off is over every frame searches the whole annulus: during the climb the
        ring covers less floor, and a line end behind the start must not lock the search sector.
        """
        frame = self.ips.check_frame(frame_rgb)
        tel = self._telemetry
        frozen = self.freeze.observe(frame, tel.position_ned_m if tel else None)
        if frozen and self._latest is not None:
            return self._latest  # what this frame showed already; not acted on again
        if self.state is MissionState.TAKEOFF:
            self.ips.reset()
            if self.tracker:
                self.tracker.reset()
            if self.hough:
                self.hough.reset()
        searching = self.state in _MARKER_SEARCH_STATES
        if self.hough:
            result = self.hough.process(frame, self._telemetry)
        else:
            result = self.ips.process(frame, detect_marker=searching and not self.tracker)
        if self.tracker and self._telemetry is not None:
            result = self.tracker.refine(result, self._telemetry, searching)
            self._marker_ne = self.tracker.marker_ne(result, self._telemetry)
            if self.carrot and result.flag_vtp:
                self.carrot.on_map(self._map(result, self._telemetry), self._marker_ne)
        self._latest, self._latest_s, self._unseen = result, t_s, True
        if result.flag_vtp:
            self._kick.on_error(t_s, result.error_px)
        return result

    def step(self, t_s: float, telemetry: Telemetry) -> Decision:
        """One planner period: update the state machine and plan the setpoint."""
        refusal = self.envelope.admit(t_s, telemetry)
        if refusal is not None and self.envelope.jumped is not None:
            # nothing the core knows fits the moved estimate: land at once, where it is
            self.mission.abort(t_s, f"{refusal}; landing at once")
        if refusal is None:
            self._telemetry = telemetry
        elif self._telemetry is None:
            return self._refused_from_the_start(t_s, refusal)
        else:
            telemetry = self._telemetry  # hold on the last sample the envelope admitted
        if self._yaw_rad is None:
            self._yaw_rad = telemetry.yaw_rad
        if self.tracker and refusal is None:
            self.tracker.remember(telemetry)
        vision = None
        if self._unseen and self._latest is not None and refusal is None:
            r = self._latest
            error = r.marker_error_px
            if self.tracker and self._marker_ne is not None:  # centred over it, tilt or not
                error = self.tracker.level_error_px(telemetry, *self._marker_ne,
                                                    self.params.planner.height_m)
            vision = VisionFlags(r.flag_vtp, r.flag_marker, error)
            self._unseen = False
        state = self._update(t_s, telemetry, vision, refusal)
        planned = self._plan(t_s, state, telemetry)
        if not self.envelope.contains(planned):  # never given out; hold (then land) instead
            fault = self.envelope.why_outside(planned)
            state = self._update(t_s, telemetry, None, fault)
            planned = self.envelope.clamp(self._plan(t_s, state, telemetry))  # the hold: finite
        land = state in _LANDING_STATES
        # every field in order, by tuple.__new__: half the time of Decision's own __new__
        return _new(Decision, (t_s, state, planned, land, self.mission.reason))

    def _update(
        self, t_s: float, telemetry: Telemetry, vision: VisionFlags | None, fault: str | None
    ) -> MissionState:
        before = self.state
        state = self.mission.update(t_s, telemetry, vision, self._latest_s, fault,
                                    self.freeze.frozen)
        if self._anchor is None or state is not before:
            self._anchor = self.envelope.clamp(self._hold_here(telemetry))
            self._approach.reset()
            if self.carrot:
                self.carrot.reset()
        return state

    @property
    def safety_fault(self) -> str | None:
        return self.mission.fault

    @property
    def frames_stopped(self) -> bool:
        return self.mission.frames_stopped

    @property
    def marker_ne(self) -> tuple[float, float] | None:
        return self._marker_ne

    def hold_setpoint(self) -> Setpoint | None:
        tel = self._telemetry
        if tel is None or self._yaw_rad is None:
            return None
        return self.envelope.clamp(Setpoint(*tel.position_ned_m, self._yaw_rad))

    def _refused_from_the_start(self, t_s: float, refusal: str) -> Decision:
        """No telemetry was ever admitted: there is no position to hold, so land where it is.

        A landing decision's setpoint is not flown (the autopilot lands where the vehicle is);
        this one holds zeros because nothing finite is known to put in it.
        """
        self.mission.abort(t_s, f"{refusal} from the start; landing")
        return Decision(t_s, self.state, Setpoint(0.0, 0.0, 0.0, 0.0), True, self.mission.reason)

    def _map(self, result: IpsResult, telemetry: Telemetry) -> LineMap:
        """The frame's line ahead, on the floor (docs/algorithm.md, 'Redline's trajectory')."""
        assert self.chain and self.tracker and self.carrot and result.vtp_rc
        assert result.bearing_rad is not None
        bearings = [result.bearing_rad]  # from the vehicle to the VTP; the line's own, if mapped
        if self.carrot.line is not None:
            vtp_n, vtp_e = self.tracker.floor_ne(telemetry, *(np.array([e]) for e in
                                                             result.error_px))
            heading = self.carrot.line.heading_near(float(vtp_n[0]), float(vtp_e[0]),
                                                    self.params.trajectory.reuse_heading_m)
            if heading is not None:
                bearings.insert(0, heading - telemetry.yaw_rad)  # nadir camera: yaw only
        chains = [self.chain.polyline_rc(result.mask, result.vtp_rc, b) for b in bearings]
        rc = np.array(max(chains, key=len))  # the first of the longest: past a sharp corner too
        r0, c0 = result.centre_rc
        north, east = self.tracker.floor_ne(telemetry, r0 - rc[:, 0], rc[:, 1] - c0)
        return LineMap(np.column_stack([north, east]), self.ips.kernels)

    def _marker_height(self, telemetry: Telemetry) -> float:
        """END_MARKER's body height: lower as the marker comes nearer (docs/algorithm.md,
        'Redline's trajectory')."""
        assert self._marker_ne is not None
        t = self.params.tracking
        north, east, _ = telemetry.position_ned_m
        off = math.hypot(self._marker_ne[0] - north, self._marker_ne[1] - east)
        return min(t.marker_height_m + t.marker_descent_slope * off, self.params.planner.height_m)

    def _hold_here(self, telemetry: Telemetry) -> Setpoint:
        north, east, _ = telemetry.position_ned_m
        assert self._yaw_rad is not None
        return Setpoint(north, east, -self.params.planner.height_m, self._yaw_rad)

    def _plan(self, t_s: float, state: MissionState, telemetry: Telemetry) -> Setpoint:
        p = self.params.planner
        anchor = self._anchor
        assert anchor is not None and self._yaw_rad is not None
        r = self._latest
        if self.hough and state in (MissionState.FOLLOWING, MissionState.END_MARKER):
            planned = self.hough.setpoint(state is MissionState.FOLLOWING, telemetry, p.height_m,
                                          self._yaw_rad)
            if planned is None:
                return anchor
            self._yaw_rad = planned.yaw_rad  # the heading held from here on: the one commanded
            return planned
        if state is _FOLLOWING and self.carrot:
            planned = self.carrot.setpoint(t_s, telemetry, p.height_m, self._yaw_rad)
            if planned is not None:
                return planned
        if state is _FOLLOWING and r is not None:
            kick = self._kick.extra_px(t_s)
            error = (r.error_px[0] + kick[0], r.error_px[1] + kick[1])
            height = p.height_m
            if self.tracker and self.tracker.beyond:  # toward a line seen from a search's height:
                # keep the height, and the line in view, until the annulus finds it
                height = min(max(height, telemetry.height_m), self._search_height_m)
            return lead_setpoint(telemetry, error, p.alpha_m_per_px, height, self._yaw_rad)
        if state is _END_MARKER and self.tracker and self._marker_ne is not None:
            north, east = self._approach.target_ne(t_s, telemetry, self._marker_ne)
            return Setpoint(north, east, -self._marker_height(telemetry), self._yaw_rad)
        if state is _END_MARKER and r is not None:
            return lead_setpoint(
                telemetry, r.marker_error_px, p.beta_m_per_px, p.height_m, self._yaw_rad
            )
        if state in _LANDING_STATES:
            return Setpoint(anchor.north_m, anchor.east_m, 0.0, anchor.yaw_rad)
        if self.tracker and self.mission.searching:  # climb where it was: the view widens
            return anchor._replace(down_m=-self._search_height_m)
        return anchor  # TAKEOFF and HOLDING hold where they began
