"""The physics rate, and time as a whole number of physics steps.

200 Hz by default (:data:`DEFAULT_PHYSICS_RATE_HZ`). The competition's controller and the
paper's path planner both run at 200 Hz (T_PP = 5 ms), so one physics step is one control step
is one planner step, and the 5 Hz camera is every 40th step. The fastest closed-loop modes
(attitude ~30 rad/s, rotor lag 0.05 s) are far below the 200 Hz step's limit: a 1 m step flown at
200 Hz stays within 4 mm of the same flight at 2 kHz (tests/simbridge/test_vehicle.py). 400 Hz
would halve the budget for rendering and image processing in the >= 50x real-time lockstep run.
"""

from __future__ import annotations

from simbridge.autopilot.rules import AutopilotError

DEFAULT_PHYSICS_RATE_HZ = 200  # see the module docstring
PLANNER_RATE_HZ = 200  # T_PP = 5 ms (paper Table I): the physics rate must be a multiple
CAMERA_RATE_HZ = 5  # T_IPS = 0.2 s (paper Table I): the physics rate must be a multiple


def checked_physics_rate(physics_rate_hz: int) -> int:
    """``physics_rate_hz`` as an int; raises unless it is a multiple of both rates above."""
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
    return int(physics_rate_hz)


def steps_in(period_s: float, physics_rate_hz: int) -> int:
    """Physics steps in ``period_s``; raises if the period is not a whole number of steps."""
    steps = round(period_s * physics_rate_hz)
    if steps < 1 or abs(steps - period_s * physics_rate_hz) > 1e-6:
        raise AutopilotError(
            f"period {period_s} s is not a whole number of {physics_rate_hz} Hz physics "
            f"steps; use a multiple of {1.0 / physics_rate_hz} s"
        )
    return steps
