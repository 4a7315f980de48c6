"""What the simulated vehicle really did, for judging a real-time flight from outside
(``simbridge serve --truth-out``): its true position a few times a second, whether it was
armed and on the ground, and each change of flight mode, written as JSON when serve stops.

The companion sees only the estimate the autopilot reports; the truth is what a fence, a
distance from the line or a touch-down is judged on (the fault matrix reads it).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from simbridge.autopilot.autopilot import Autopilot
from simbridge.autopilot.modes import LandedState

TRUTH_RATE_HZ = 20.0  # ours: a sample every 5 cm at the fastest flight speeds


class TruthRecorder:
    """Samples ``autopilot`` every ``1 / rate_hz`` of simulated time; :meth:`write` saves them."""

    def __init__(self, autopilot: Autopilot, rate_hz: float = TRUTH_RATE_HZ) -> None:
        self.ap = autopilot
        self.period_steps = max(1, round(autopilot.physics_rate_hz / rate_hz))
        self.samples: list[tuple[float, float, float, float, bool, bool]] = []
        self.modes: list[tuple[float, str]] = []  # (t_s, mode) at each change

    def step(self, k: int) -> None:
        """Called after physics step ``k``; records every ``period_steps``-th."""
        if k % self.period_steps:
            return
        truth = self.ap.ground_truth()
        if not self.modes or self.modes[-1][1] != truth.mode.name:
            self.modes.append((round(truth.t_s, 4), truth.mode.name))
        n, e, d = truth.position_ned_m
        self.samples.append((round(truth.t_s, 4), n, e, d, truth.armed,
                             truth.landed_state is LandedState.ON_GROUND))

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
