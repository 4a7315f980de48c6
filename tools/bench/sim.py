"""What the simulator costs: a camera frame, a physics + control step, an autopilot step.

* render: one frame of :class:`simbridge.sensors.camera.Camera` over the default track's floor,
  from a hovering pose (1.1 m, rolled 3 deg, pitched -2 deg, yawed 0.3 rad, drifting 1 mm south
  a frame) at 160x120 (supersample 1 and 2) and 640x480, after 10 frames of warm-up: the median
  of --frames frames, in ms (cv2 with its default threads, as simbridge runs it);
* physics + control: one :class:`simbridge.vehicle.quadrotor.Quadrotor` step with the command of
  each controller preset, from a hover at 1 m flying to a point about 0.5 m away and holding it;
* autopilot: one :meth:`simbridge.autopilot.autopilot.Autopilot.step` and ``telemetry()``, PX4
  rules, each controller, flying offboard after take-off (the position target streamed at 20 Hz,
  as the companion does).

A step figure is the median over --reps repetitions of --steps steps, in microseconds per step;
one flight goes on through the repetitions. Times are wall-clock (``time.perf_counter``).

    redline-bench-sim [--frames 200] [--reps 31] [--steps 2000] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import time
from dataclasses import asdict, dataclass

from simbridge.autopilot.autopilot import Autopilot
from simbridge.autopilot.modes import CommandResult, FlightMode
from simbridge.autopilot.rules import AutopilotRules
from simbridge.sensors.camera import Camera, CameraParams
from simbridge.vehicle.controller import create_controller
from simbridge.vehicle.controller_params import CONTROLLER_PRESETS
from simbridge.vehicle.quadrotor import MamboParams, Quadrotor
from simbridge.vehicle.rotation import quaternion_from_euler, rotation_from_quaternion
from simbridge.world.floor import FloorMap
from simbridge.world.track import builtin_track

RENDER_CASES = ((160, 120, 1), (160, 120, 2), (640, 480, 1))  # width, height, supersample
WARM_UP_FRAMES = 10
HOVER_NED_M = (0.0, 0.0, -1.1)
TILT_RPY_RAD = (math.radians(3.0), math.radians(-2.0), 0.3)
DT_S = 1.0 / 200.0  # the autopilot's default physics step
VEHICLE_START_NED_M = (0.0, 0.0, -1.0)
VEHICLE_TARGET_NED_M = (0.5, 0.2, -1.0)
OFFBOARD_TARGET = (0.5, 0.2, -1.1, 0.0)  # north, east, down (m), yaw (rad)
STREAM_HZ = 20
SETTLE_S = 6.0  # take-off (1.1 m) and the setpoint stream PX4 wants before OFFBOARD


class BenchError(RuntimeError):
    """The flight a figure needs did not happen (a refused command, a failsafe)."""


@dataclass(frozen=True)
class RenderTiming:
    """One frame size's result."""

    width_px: int
    height_px: int
    supersample: int
    ms_per_frame: float


@dataclass(frozen=True)
class StepTiming:
    """One controller's result."""

    controller: str
    us_per_step: float


def render_time(width: int, height: int, supersample: int, floor: FloorMap,
                frames: int) -> RenderTiming:
    """The median wall time of one frame over ``frames`` frames."""
    params = CameraParams(width_px=width, height_px=height, supersample=supersample)
    camera = Camera(params, floor)
    rotation = rotation_from_quaternion(*quaternion_from_euler(*TILT_RPY_RAD))
    for _ in range(WARM_UP_FRAMES):
        camera.render(HOVER_NED_M, rotation)
    north, east, down = HOVER_NED_M
    times = []
    for i in range(frames):
        t0 = time.perf_counter()
        camera.render((north - 0.001 * i, east, down), rotation)
        times.append(time.perf_counter() - t0)
    return RenderTiming(width, height, supersample, statistics.median(times) * 1e3)


def physics_step_time(preset: str, steps: int, reps: int) -> StepTiming:
    """Median microseconds per ``Quadrotor.step(dt, controller.update(...))``."""
    params = MamboParams()
    vehicle = Quadrotor(params, VEHICLE_START_NED_M)
    vehicle.t1 = vehicle.t2 = vehicle.t3 = vehicle.t4 = params.hover_thrust_per_rotor_n
    controller = create_controller(preset, params)
    step, update = vehicle.step, controller.update
    target, dt = VEHICLE_TARGET_NED_M, DT_S
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        for _ in range(steps):
            step(dt, update(dt, vehicle, target, 0.0))
        times.append(time.perf_counter() - t0)
    if not math.isfinite(vehicle.n_m):
        raise BenchError(f"{preset}: the vehicle's state is not finite")
    return StepTiming(preset, statistics.median(times) / steps * 1e6)


class _OffboardFlight:
    """An autopilot stepped on an exact simulated clock, streaming the offboard target."""

    def __init__(self, controller: str) -> None:
        self.ap = Autopilot(AutopilotRules.px4(), controller)
        self.k = 0
        self.every = round(self.ap.physics_rate_hz / STREAM_HZ)
        if self.ap.arm(0.0) != CommandResult.ACCEPTED or self.ap.takeoff(0.0) != (
                CommandResult.ACCEPTED):
            raise BenchError(f"{controller}: arming or take-off refused: {self.ap.refusal_reason}")
        self.run(round(SETTLE_S * self.ap.physics_rate_hz))
        if self.ap.set_mode(self.t, FlightMode.OFFBOARD) != CommandResult.ACCEPTED:
            raise BenchError(f"{controller}: OFFBOARD refused: {self.ap.refusal_reason}")

    @property
    def t(self) -> float:
        return self.k / self.ap.physics_rate_hz

    def run(self, steps: int) -> None:
        ap, rate, every = self.ap, self.ap.physics_rate_hz, self.every
        step, telemetry, target = ap.step, ap.telemetry, ap.set_position_target
        for k in range(self.k + 1, self.k + steps + 1):
            t = k / rate
            if k % every == 0:
                target(t, *OFFBOARD_TARGET)
            step(t)
            telemetry()
        self.k += steps


def autopilot_step_time(controller: str, steps: int, reps: int) -> StepTiming:
    """Median microseconds per ``Autopilot.step`` + ``telemetry()``, flying offboard."""
    flight = _OffboardFlight(controller)
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        flight.run(steps)
        times.append(time.perf_counter() - t0)
    if flight.ap.mode != FlightMode.OFFBOARD:
        raise BenchError(f"{controller}: left OFFBOARD ({flight.ap.failsafe_reason})")
    return StepTiming(controller, statistics.median(times) / steps * 1e6)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="redline-bench-sim",
                                 description=(__doc__ or "").split("\n\n")[0])
    ap.add_argument("--frames", type=int, default=200,
                    help="frames rendered per size (default: %(default)s)")
    ap.add_argument("--reps", type=int, default=31,
                    help="repetitions of --steps steps (default: %(default)s)")
    ap.add_argument("--steps", type=int, default=2000,
                    help="steps per repetition (default: %(default)s)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args(argv)
    if min(args.frames, args.reps, args.steps) < 1:
        ap.error("--frames, --reps and --steps must be >= 1")
    floor = FloorMap(builtin_track())
    renders = [render_time(w, h, s, floor, args.frames) for w, h, s in RENDER_CASES]
    physics = [physics_step_time(p, args.steps, args.reps) for p in CONTROLLER_PRESETS]
    autopilot = [autopilot_step_time(p, args.steps, args.reps) for p in CONTROLLER_PRESETS]
    if args.json:
        print(json.dumps({"frames": args.frames, "reps": args.reps, "steps": args.steps,
                          "render": [asdict(r) for r in renders],
                          "physics_and_control": [asdict(r) for r in physics],
                          "autopilot": [asdict(r) for r in autopilot]}, indent=2))
        return 0
    of_steps = f"median of {args.reps} x {args.steps} steps"
    for r in renders:
        print(f"render {r.width_px}x{r.height_px} supersample {r.supersample}: "
              f"median {r.ms_per_frame:.3f} ms (of {args.frames} frames)")
    for s in physics:
        print(f"{s.controller}: {s.us_per_step:.1f} us per physics + control step ({of_steps})")
    for s in autopilot:
        print(f"{s.controller}: {s.us_per_step:.1f} us per Autopilot.step + telemetry() "
              f"({of_steps})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
