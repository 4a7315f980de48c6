"""Lockstep flight: vehicle, autopilot, camera and a pilot in one process on simulated time.

The simulator calls the pilot directly (the :class:`Pilot` protocol: frames and telemetry in,
:class:`PilotOutput` out), so a 30 s mission runs in a fraction of a second and one seed always
gives the same numbers. The planner period is a whole number of physics steps, or it is an error;
the camera may run at any rate, each frame taken on the first step at or after its time
(:class:`~simbridge.autopilot.physics_rate.CaptureSteps`) and stamped with that step's time.
The sequencing is the one a companion flies over MAVLink: arm and take off, stream setpoints,
switch to offboard once the pilot has left its take-off state, land when the pilot says so.
"""

from __future__ import annotations

import dataclasses
import itertools
import logging
import math
import time
from dataclasses import dataclass, field
from typing import NamedTuple, Protocol

import numpy as np
from numpy.typing import NDArray

from simbridge.autopilot.autopilot import Autopilot
from simbridge.autopilot.modes import FlightMode, LandedState
from simbridge.autopilot.physics_rate import CaptureSteps
from simbridge.autopilot.precland_px4 import Px4PrecisionLanding
from simbridge.autopilot.rules import AutopilotError, AutopilotRules
from simbridge.autopilot.telemetry import VehicleTelemetry
from simbridge.lockstep.metrics import FlightRecord
from simbridge.sensors.camera import Camera, CameraParams
from simbridge.sensors.frame_queue import FrameQueue
from simbridge.world.floor import FloorParams
from simbridge.world.floor_cache import shared_floor_map
from simbridge.world.track import Track

log = logging.getLogger(__name__)

# The members every step compares against, read once (docs/design.md, "Two ways to fly the
# simulator").
_OFFBOARD = FlightMode.OFFBOARD
_IN_AIR = LandedState.IN_AIR
_ON_GROUND = LandedState.ON_GROUND


class PilotOutput(NamedTuple):
    """What a pilot answers every planner period (a named tuple: one is built every step, in
    a third of a frozen dataclass's time)."""

    position_ned_m: tuple[float, float, float]
    yaw_rad: float
    land: bool
    state: str  # the pilot's own name for its state (for time-in-state)
    following: bool  # path error is sampled while this is true
    failure: str | None = None  # set when the pilot lands off the marker or gives up
    velocity_ned_m_s: tuple[float, float, float] | None = None  # the setpoint's feed-forward
    marker_ne: tuple[float, float] | None = None  # the marker on the floor, newest frame


class Pilot(Protocol):
    """The small interface the simulator flies: the companion core fits it through an adapter."""

    def on_frame(self, t_s: float, frame_rgb: NDArray[np.uint8]) -> None: ...

    def step(self, t_s: float, telemetry: VehicleTelemetry) -> PilotOutput: ...


@dataclass(frozen=True)
class LockstepParams:
    """One simulated flight's set-up."""

    controller: str = "simulink"  # controller preset: the competition's or PX4's
    planner_period_s: float = 5e-3  # T_PP, paper Table I
    camera: CameraParams = field(default_factory=CameraParams)
    floor: FloorParams = field(default_factory=FloorParams)
    takeoff_altitude_m: float = 1.1  # z_H of the authors' model (camera 1 m above the floor)
    max_time_s: float = 180.0  # give up after this much simulated time
    seed: int = 0
    precision_landing: bool = False  # the marker as landing targets, the descent to PX4's
    # precision landing (docs/mavlink.md, "Precision landing")

    def __post_init__(self) -> None:
        if self.max_time_s <= 0:
            raise ValueError("max_time_s must be > 0")


def _planner_steps(ap: Autopilot, period_s: float) -> int:
    try:
        return ap.steps_per_period(period_s)
    except AutopilotError as exc:
        raise AutopilotError(f"planner: {exc}") from None


def fly(track: Track, pilot: Pilot, params: LockstepParams = LockstepParams()) -> FlightRecord:
    """Fly one mission to touch-down (or the time limit) and return what happened."""
    wall0 = time.perf_counter()
    rules = AutopilotRules.px4()
    ap = Autopilot(rules=rules, controller=params.controller, seed=params.seed)
    if params.precision_landing:
        ap.precland = Px4PrecisionLanding(ap.home_ned_m[2])
    targeted = 0  # frames whose marker went to the precision landing
    dt = ap.dt_s
    pp_steps = _planner_steps(ap, params.planner_period_s)
    captures = CaptureSteps(params.camera.rate_hz, ap.physics_rate_hz)
    latency_steps = round(params.camera.latency_s / dt) if params.camera.latency_s else 0
    camera_params = dataclasses.replace(params.camera, seed=params.seed)
    camera = Camera(camera_params, shared_floor_map(track, params.floor))
    frame_queue: FrameQueue[NDArray[np.uint8]] = FrameQueue(captures.step_of, latency_steps)

    def render(_: float) -> NDArray[np.uint8]:
        truth = ap.ground_truth()
        return camera.render(truth.position_ned_m, np.asarray(truth.rotation_body_to_ned))

    t_log: list[float] = []
    pos_log: list[tuple[float, float, float]] = []
    vel_log: list[tuple[float, float, float]] = []
    sp_log: list[tuple[float, float, float]] = []
    state_log: list[str] = []
    follow_log: list[bool] = []

    ap.arm(0.0)
    ap.takeoff(0.0, params.takeoff_altitude_m)
    was_airborne = False
    touchdown_s: float | None = None
    touchdown_ne: tuple[float, float] | None = None
    land_sent = False
    frames = 0
    pilot_failure: str | None = None
    max_steps = math.ceil(params.max_time_s / dt)
    frame_due = frame_queue.next_event()  # no capture nor delivery before this step
    telemetry, ground_truth, step = ap.telemetry, ap.ground_truth, ap.step
    pilot_step, set_target = pilot.step, ap.set_position_target
    log_t, log_pos, log_vel = t_log.append, pos_log.append, vel_log.append
    log_sp, log_state, log_follow = sp_log.append, state_log.append, follow_log.append
    k = 0
    for k in range(max_steps + 1):
        t = k * dt
        tel = telemetry()  # what the autopilot reports: the pilot flies on this
        truth = ground_truth()  # what is: the camera and the metrics see this
        if k >= frame_due:
            for captured, frame in frame_queue.step(k, render):
                pilot.on_frame(captured * dt, frame)
                frames += 1
            frame_due = frame_queue.next_event()
        landed = tel.landed_state
        if k % pp_steps == 0:
            sp, yaw, land, state, following, failure, velocity, marker = pilot_step(t, tel)
            pilot_failure = failure or pilot_failure
            if ap.precland is not None and marker is not None and frames > targeted:
                ap.precland.targets.observe(t, (*marker, 0.0))  # on the floor
                targeted = frames
            if land:
                if not land_sent:
                    precise = (ap.precland is not None and state == "LANDING"
                               and ap.precland.targets.count > 0)
                    ap.precision_land(t) if precise else ap.land(t)
                    land_sent = True
            else:
                set_target(t, *sp, yaw, velocity)
                # the snapshot's mode and landed state are the autopilot's: no command since
                # changed them (a target changes neither)
                if tel.mode is not _OFFBOARD and state != "TAKEOFF" and landed is _IN_AIR:
                    ap.set_mode(t, _OFFBOARD)
            log_t(t)
            log_pos(truth.position_ned_m)
            log_vel(truth.velocity_ned_m_s)
            log_sp(sp)
            log_state(state)
            log_follow(following)
        if landed is _IN_AIR:
            was_airborne = True
        elif was_airborne and landed is _ON_GROUND and touchdown_s is None:
            touchdown_s = t
            touchdown_ne = (truth.position_ned_m[0], truth.position_ned_m[1])
        if touchdown_s is not None and not ap.armed:
            break
        step(t)
    return FlightRecord(
        track=track,
        t_s=np.fromiter(t_log, np.float64, len(t_log)),
        position_ned_m=_rows(pos_log),
        velocity_ned_m_s=_rows(vel_log),
        setpoint_ned_m=_rows(sp_log),
        state=tuple(state_log),
        following=np.fromiter(follow_log, np.bool_, len(follow_log)),
        takeoff_s=0.0,
        touchdown_s=touchdown_s,
        touchdown_ne_m=touchdown_ne,
        failsafe=ap.failsafe_reason,
        pilot_failure=pilot_failure,
        timed_out=touchdown_s is None,
        sim_time_s=k * dt,
        wall_time_s=time.perf_counter() - wall0,
        frames=frames,
    )


def _rows(log3: list[tuple[float, float, float]]) -> NDArray[np.float64]:
    """(N, 3) array of N 3-tuples: flattened through an iterator, 4 times as fast as
    ``np.array`` (which works out the nesting first), the same values."""
    flat = itertools.chain.from_iterable(log3)
    return np.fromiter(flat, np.float64, 3 * len(log3)).reshape(len(log3), 3)
