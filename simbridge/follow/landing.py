"""Where a followed vehicle touched down, judged on the pose the bridge renders from (the
simulator's ground truth when the SITL gives it, docs/sitl.md 'The true world'): the landing
error of the competition's metrics (simbridge/lockstep/metrics.py), from the marker's centre in
the track's frame. Pure: the bridge hands it every rendered pose.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

AIRBORNE_M = 0.3  # above the floor: the vehicle flies (ours)
ON_FLOOR_M = 0.1  # then below this: it touched down (ours)


@dataclass
class TouchdownWatch:
    """The first touch-down after the vehicle was airborne."""

    marker_ne_m: tuple[float, float]  # the marker's centre, track frame
    airborne: bool = False
    touchdown_ne_m: tuple[float, float] | None = None
    source: str | None = None  # the message the touch-down was judged on

    def add(self, position_track_m: tuple[float, float, float], source: str) -> float | None:
        """One rendered pose (track frame, down from the floor); the landing error (m) at the
        first touch-down, else None."""
        north, east, down = position_track_m
        if -down > AIRBORNE_M:
            self.airborne = True
        elif self.airborne and -down < ON_FLOOR_M and self.touchdown_ne_m is None:
            self.touchdown_ne_m, self.source = (north, east), source
            return self.landing_error_m
        return None

    @property
    def landing_error_m(self) -> float | None:
        if self.touchdown_ne_m is None:
            return None
        return math.hypot(self.touchdown_ne_m[0] - self.marker_ne_m[0],
                          self.touchdown_ne_m[1] - self.marker_ne_m[1])

    def as_dict(self) -> dict[str, Any]:
        return {"landing_error_m": self.landing_error_m, "touchdown_ne_m": self.touchdown_ne_m,
                "judged_on": self.source, "airborne": self.airborne}
