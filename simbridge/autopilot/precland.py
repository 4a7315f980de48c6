"""Precision landing, the part both stacks share: the landing target's measurements and what a
stack's precision landing steers (docs/mavlink.md, "Precision landing").

A stack's precision landing (:mod:`.precland_px4`, :mod:`.precland_ardupilot`) is a
:class:`PrecisionLanding`: the autopilot gives it each LANDING_TARGET (as a local NED position,
stamped on arrival) and, every physics step while it lands in precision, lets it steer the
landing :class:`~simbridge.autopilot.targets.Setpoints` (where over the floor, and whether to
descend or hold a height). Nothing here reads a clock.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Protocol

from simbridge.autopilot.modes import Severity
from simbridge.autopilot.targets import Setpoints, Vec3
from simbridge.vehicle.quadrotor import KinematicState

Say = Callable[[float, Severity, str], None]


class LandingTargets:
    """The newest landing target (local NED, m) and when it came (autopilot clock, s)."""

    def __init__(self) -> None:
        self.position: Vec3 | None = None
        self.t_s = -math.inf
        self.new = False  # one came since the last step that looked
        self.count = 0

    def observe(self, t_s: float, position: Vec3) -> None:
        self.position, self.t_s, self.new = position, t_s, True
        self.count += 1

    def age_s(self, t_s: float) -> float:
        return t_s - self.t_s

    def take_new(self) -> bool:
        """Whether a target came since the last call."""
        new, self.new = self.new, False
        return new


def horizontal_distance_m(est: KinematicState, ne: tuple[float, float]) -> float:
    return math.hypot(ne[0] - est.n_m, ne[1] - est.e_m)


class PrecisionLanding(Protocol):
    """One stack's precision landing (see the module docstring)."""

    targets: LandingTargets

    def start(self, t_s: float, est: KinematicState) -> None:
        """The landing begins (the mode is entered) with the vehicle at ``est``."""

    def guide(self, t_s: float, est: KinematicState, sp: Setpoints, say: Say) -> None:
        """One physics step: set ``sp.land_ne`` and ``sp.land_hold_d`` (None: descend)."""

    def state_name(self) -> str:
        """The phase it is in, for logs and tests."""
