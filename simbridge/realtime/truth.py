"""What the simulated vehicle really did in a real-time flight, judged as a lockstep flight is.

``simbridge serve`` keeps a :class:`TruthRecorder`: the true position a few times a second,
whether the vehicle was armed and on the ground, and each change of flight mode. At the first
touch-down after a flight it logs the competition's metrics (:mod:`simbridge.lockstep.metrics`,
one definition): landing error from the marker's centre, path error, mission time.
``--truth-out`` writes the samples as JSON when serve stops, ``--metrics-json`` the metrics.

The companion sees only the estimate the autopilot reports; the truth is what a fence, a
distance from the line or a touch-down is judged on (the fault matrix reads it).

Real time knows nothing of the companion's mission state, so the record counts the vehicle as
following the line while it is airborne in offboard control; mission time runs from the
take-off command (the land detector taking off) to the first touch-down after it.
"""

from __future__ import annotations

import json
import logging
import math
from pathlib import Path
from typing import Any

import numpy as np

from simbridge.autopilot.autopilot import Autopilot
from simbridge.autopilot.modes import FlightMode, LandedState
from simbridge.lockstep.metrics import FlightRecord, Metrics, compute_metrics
from simbridge.world.track import Track

log = logging.getLogger(__name__)

TRUTH_RATE_HZ = 20.0  # ours: a sample every 5 cm at the fastest flight speeds


class TruthRecorder:
    """Samples ``autopilot`` every ``1 / rate_hz`` of simulated time over ``track``."""

    def __init__(self, autopilot: Autopilot, track: Track, rate_hz: float = TRUTH_RATE_HZ
                 ) -> None:
        self.ap = autopilot
        self.track = track
        self.period_steps = max(1, round(autopilot.physics_rate_hz / rate_hz))
        self.samples: list[tuple[float, float, float, float, bool, bool]] = []
        self.modes: list[tuple[float, str]] = []  # (t_s, mode) at each change
        self._velocities: list[tuple[float, float, float]] = []
        self._targets: list[tuple[float, float, float]] = []
        self._following: list[bool] = []
        self.takeoff_s: float | None = None  # the land detector's TAKEOFF, to the step
        self.touchdown_s: float | None = None  # the first ON_GROUND after being in the air
        self._touchdown_ne: tuple[float, float] | None = None
        self._airborne = False
        self.frames = 0  # camera frames delivered, set by the loop

    def step(self, k: int) -> None:
        """Called after physics step ``k``: the take-off and touch-down at every step, a sample
        every ``period_steps``-th."""
        ap = self.ap
        landed = ap.landed_state
        if self.takeoff_s is None and landed is LandedState.TAKEOFF:
            self.takeoff_s = ap.t_s
        if landed is LandedState.IN_AIR:
            self._airborne = True
        elif self._airborne and landed is LandedState.ON_GROUND and self.touchdown_s is None:
            self.touchdown_s = ap.t_s
            n, e, _ = ap.ground_truth().position_ned_m
            self._touchdown_ne = (n, e)
            log.info("touch-down (truth): %s", _line(self.metrics()))
        if k % self.period_steps:
            return
        truth = ap.ground_truth()
        if not self.modes or self.modes[-1][1] != truth.mode.name:
            self.modes.append((round(truth.t_s, 4), truth.mode.name))
        n, e, d = truth.position_ned_m
        on_ground = truth.landed_state is LandedState.ON_GROUND
        self.samples.append((round(truth.t_s, 4), n, e, d, truth.armed, on_ground))
        self._velocities.append(truth.velocity_ned_m_s)
        self._targets.append(truth.target_position_ned_m or (math.nan,) * 3)
        self._following.append(truth.mode is FlightMode.OFFBOARD and not on_ground)

    def record(self) -> FlightRecord:
        """The flight so far, as the lockstep metrics take it."""
        t = np.array([s[0] for s in self.samples], dtype=float)
        last_s = float(t[-1]) if len(t) else self.ap.t_s
        return FlightRecord(
            track=self.track, t_s=t,
            position_ned_m=np.array([s[1:4] for s in self.samples], dtype=float).reshape(-1, 3),
            velocity_ned_m_s=np.array(self._velocities, dtype=float).reshape(-1, 3),
            setpoint_ned_m=np.array(self._targets, dtype=float).reshape(-1, 3),
            state=tuple(mode for mode in self._mode_per_sample()),
            following=np.array(self._following, dtype=bool),
            takeoff_s=self.takeoff_s if self.takeoff_s is not None else 0.0,
            touchdown_s=self.touchdown_s, touchdown_ne_m=self._touchdown_ne,
            failsafe=self.ap.failsafe_reason, pilot_failure=None,
            timed_out=self.touchdown_s is None, sim_time_s=last_s, wall_time_s=last_s,
            frames=self.frames)

    def metrics(self) -> Metrics:
        return compute_metrics(self.record())

    def to_json(self) -> dict[str, Any]:
        truth = self.ap.ground_truth()
        return {
            "columns": ["t_s", "north_m", "east_m", "down_m", "armed", "on_ground"],
            "samples": self.samples,
            "final": {"t_s": truth.t_s, "position_ned_m": truth.position_ned_m,
                      "armed": truth.armed, "mode": truth.mode.name,
                      "landed_state": truth.landed_state.name,
                      "failsafe": truth.failsafe_reason},
            "modes": self.modes,
        }

    def write(self, path: Path) -> None:
        path.write_text(json.dumps(self.to_json()) + "\n")

    def write_metrics(self, path: Path) -> None:
        path.write_text(json.dumps(self.metrics().as_dict(), indent=2) + "\n")

    def _mode_per_sample(self) -> list[str]:
        out, changes, i, mode = [], self.modes, 0, ""
        for s in self.samples:
            while i < len(changes) and changes[i][0] <= s[0]:
                mode = changes[i][1]
                i += 1
            out.append(mode)
        return out


def _line(m: Metrics) -> str:
    def cm(v: float | None) -> str:
        return "-" if v is None or not math.isfinite(v) else f"{100 * v:.1f} cm"
    took = "-" if m.mission_time_s is None else f"{m.mission_time_s:.1f} s"
    verdict = "landed on the marker" if m.success else f"not a success: {m.failure}"
    return (f"{verdict}; landing error {cm(m.landing_error_m)} from the marker's centre, path "
            f"error mean {cm(m.path_error_mean_m)} max {cm(m.path_error_max_m)}, mission {took}")
