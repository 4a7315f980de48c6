"""PX4's precision landing (AUTO.PRECLAND, the navigator's precland in "required" mode), as
docs/mavlink.md ("Precision landing: PX4") describes it from PX4's sources:

    START --target seen--> HORIZONTAL_APPROACH --within PLD_HACC_RAD for 2 s--> DESCEND
    DESCEND --target older than PLD_BTOUT--> (below PLD_FAPPR_ALT: FINAL_APPROACH) else hold
        where it is and START again (one more search), FALLBACK after PLD_MAX_SRCH
    START --no target 2 s over the start point--> SEARCH: climb to PLD_SRCH_ALT above home;
        a target seen: HORIZONTAL_APPROACH after 1 s; PLD_SRCH_TOUT: FALLBACK
    FALLBACK: an ordinary landing where it is. FINAL_APPROACH: descends on its last target.

The approach flies at the height it began at; the descent follows the target horizontally.
PX4 limits the setpoint's speed on the way (its slew rate); simbridge's controller limits the
vehicle's instead.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, replace
from typing import Any

from simbridge.autopilot.modes import Severity
from simbridge.autopilot.precland import LandingTargets, Say
from simbridge.autopilot.targets import Setpoints
from simbridge.vehicle.quadrotor import KinematicState

_SETTLE_S = 2.0  # over the start point, or within PLD_HACC_RAD, this long (PX4 precland)
_ACQUIRED_S = 1.0  # a target seen while searching: approach after this (PX4 precland)
_FINAL_FRESH_S = 0.5  # below PLD_FAPPR_ALT a target older than this is lost (PX4 precland)
_START_RADIUS_M = 0.5  # "over the start point" (ours; PX4 uses its acceptance radius)
_SEARCH_STOP_M = 1.0  # a target seen while climbing: climb at most this much more (PX4)


@dataclass(frozen=True)
class Px4PrecLandParams:
    """PX4's PLD_* parameters, with PX4's defaults (src/modules/navigator/precland_params.c)."""

    btout_s: float = 5.0  # PLD_BTOUT: a target this old is lost
    hacc_rad_m: float = 0.2  # PLD_HACC_RAD: descend once this close (each axis)
    fappr_alt_m: float = 0.1  # PLD_FAPPR_ALT: lost below this height: land on the last target
    srch_alt_m: float = 10.0  # PLD_SRCH_ALT: search height above home
    srch_tout_s: float = 10.0  # PLD_SRCH_TOUT: search this long, then land normally
    max_srch: int = 3  # PLD_MAX_SRCH: searches after the target is lost

    def __post_init__(self) -> None:
        if min(self.btout_s, self.hacc_rad_m, self.fappr_alt_m, self.srch_alt_m,
               self.srch_tout_s, self.max_srch) < 0:
            raise ValueError("PLD_* parameters must be >= 0")


class Px4State(enum.Enum):
    START = "start"
    HORIZONTAL_APPROACH = "horizontal approach"
    DESCEND = "descend above target"
    FINAL_APPROACH = "final approach"
    SEARCH = "search"
    FALLBACK = "fallback"


class Px4PrecisionLanding:
    """A :class:`~simbridge.autopilot.precland.PrecisionLanding` as PX4 flies it."""

    def __init__(self, home_d_m: float, params: Px4PrecLandParams | None = None) -> None:
        self.params = params or Px4PrecLandParams()
        self.targets = LandingTargets()
        self.home_d_m = home_d_m
        self.state = Px4State.START
        self._since_s = 0.0
        self._searches = 0
        self._start_ne = (0.0, 0.0)
        self._hold_d = 0.0  # the approach's (or the search's) height
        self._timer_s: float | None = None

    def set(self, **changes: Any) -> None:
        """A parameter changed (PARAM_SET)."""
        self.params = replace(self.params, **changes)

    def state_name(self) -> str:
        return self.state.value

    def start(self, t_s: float, est: KinematicState) -> None:
        self._searches = 0
        self._start_ne = (est.n_m, est.e_m)
        self._hold_d = est.d_m
        self._enter_start(t_s)

    def _enter(self, t_s: float, state: Px4State) -> None:
        self.state, self._since_s, self._timer_s = state, t_s, None

    def _enter_start(self, t_s: float) -> bool:
        if self._searches > self.params.max_srch:
            return False
        self._searches += 1
        self._enter(t_s, Px4State.START)
        return True

    def _valid(self, t_s: float) -> bool:
        return self.targets.position is not None and self.targets.age_s(t_s) <= self.params.btout_s

    def _within(self, est: KinematicState, radius_m: float) -> bool:
        pos = self.targets.position
        assert pos is not None
        return abs(pos[0] - est.n_m) < radius_m and abs(pos[1] - est.e_m) < radius_m

    def _held(self, t_s: float, ok: bool, seconds: float) -> bool:
        """``ok`` has held ``seconds`` without a break."""
        if not ok:
            self._timer_s = None
            return False
        if self._timer_s is None:
            self._timer_s = t_s
        return t_s - self._timer_s >= seconds

    def guide(self, t_s: float, est: KinematicState, sp: Setpoints, say: Say) -> None:
        p, targets = self.params, self.targets
        fresh = targets.take_new() and self._valid(t_s)
        s = self.state
        if s is Px4State.START:
            if fresh:
                self._hold_d = est.d_m
                self._enter(t_s, Px4State.HORIZONTAL_APPROACH)
            else:
                sp.land_ne, sp.land_hold_d = self._start_ne, self._hold_d
                over = abs(self._start_ne[0] - est.n_m) + abs(self._start_ne[1] - est.e_m)
                if self._held(t_s, over < _START_RADIUS_M, _SETTLE_S):
                    if p.srch_tout_s > 0:
                        say(t_s, Severity.INFO, "Climbing to search altitude.")
                        self._hold_d = self.home_d_m - p.srch_alt_m
                        self._enter(t_s, Px4State.SEARCH)
                    else:
                        self._fall_back(t_s, est, sp, say)
                return
        if self.state is Px4State.HORIZONTAL_APPROACH:
            if not self._valid(t_s) and self._within(est, p.hacc_rad_m):
                self._lost(t_s, est, sp, say, "horizontal approach")
                return
            if self._held(t_s, self._valid(t_s) and self._within(est, p.hacc_rad_m), _SETTLE_S):
                self._enter(t_s, Px4State.DESCEND)
            else:
                self._steer(sp, self._hold_d)
                return
        if self.state is Px4State.DESCEND:
            pos = targets.position
            assert pos is not None
            low = est.d_m - pos[2] > -p.fappr_alt_m  # closer to the target's height than this
            usable = targets.age_s(t_s) < _FINAL_FRESH_S if low else self._valid(t_s)
            if not usable:
                if low and self._valid(t_s):
                    self._enter(t_s, Px4State.FINAL_APPROACH)
                else:
                    self._lost(t_s, est, sp, say, "descending")
                return
            self._steer(sp, None)
        elif self.state is Px4State.SEARCH:
            sp.land_hold_d = self._hold_d
            if fresh and self._timer_s is None:  # seen: stop climbing, settle a second
                self._hold_d = max(self._hold_d, est.d_m - _SEARCH_STOP_M)
            if fresh or self._timer_s is not None:
                if self._held(t_s, True, _ACQUIRED_S) and self._valid(t_s):
                    self._hold_d = est.d_m
                    self._enter(t_s, Px4State.HORIZONTAL_APPROACH)
            elif t_s - self._since_s > p.srch_tout_s:
                say(t_s, Severity.WARNING, "Search timed out")
                self._fall_back(t_s, est, sp, say)

    def _steer(self, sp: Setpoints, hold_d: float | None) -> None:
        pos = self.targets.position
        assert pos is not None
        sp.land_ne, sp.land_hold_d = (pos[0], pos[1]), hold_d

    def _lost(self, t_s: float, est: KinematicState, sp: Setpoints, say: Say, when: str) -> None:
        """The target is lost: hold here and start again (a search), or land normally."""
        say(t_s, Severity.WARNING, f"Lost landing target while landing ({when}).")
        self._start_ne, self._hold_d = (est.n_m, est.e_m), est.d_m
        sp.land_ne, sp.land_hold_d = self._start_ne, self._hold_d
        if not self._enter_start(t_s):
            self._fall_back(t_s, est, sp, say)

    def _fall_back(self, t_s: float, est: KinematicState, sp: Setpoints, say: Say) -> None:
        say(t_s, Severity.WARNING, "Falling back to normal land.")
        sp.land_ne, sp.land_hold_d = (est.n_m, est.e_m), None
        self._enter(t_s, Px4State.FALLBACK)
