"""ArduPilot Copter's precision landing (LAND with PLND_ENABLED = 1), as docs/mavlink.md
("Precision landing: ArduPilot") describes it from ArduPilot's sources (AC_PrecLand and its
state machine):

* A target counts as acquired for 2 s after the last LANDING_TARGET ("PrecLand: Target Lost"
  when it stops). Acquired: LAND flies over it and descends, holding its height while the target
  is more than PLND_XY_DIST_MAX away.
* Lost, with PLND_ALT_MIN or PLND_ALT_MAX set and no rangefinder to say the target should be in
  view (ArduPilot SITL has none by default): the target is "out of range" and LAND goes on
  descending where it is, an ordinary landing.
* Lost, with both limits 0: by PLND_STRICT. 0: descend where it is. 1 and 2: descend for
  PLND_TIMEOUT after the last target, then retry (up to PLND_RET_MAX times): fly to where the
  vehicle was when it last saw the target (PLND_RET_BEHAVE 0; 1: to the target) 1.5 m higher,
  then back down to that height; still nothing: failsafe, PLND_STRICT 1 holds 7 s then
  descends, 2 holds for good.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, replace
from typing import Any

from simbridge.autopilot.modes import Severity
from simbridge.autopilot.precland import LandingTargets, Say, horizontal_distance_m
from simbridge.autopilot.targets import Setpoints, Vec3
from simbridge.vehicle.quadrotor import KinematicState

_ACQUIRED_S = 2.0  # LANDING_TARGET_TIMEOUT_MS (AC_PrecLand)
_RETRY_UP_M = 1.5  # RETRY_OFFSET_ALT_M (AC_PrecLand_StateMachine)
_RETRY_REACHED_M = 0.75  # MAX_POS_ERROR_M (AC_PrecLand_StateMachine)
_FAILSAFE_HOLD_S = 7.0  # FAILSAFE_INIT_TIMEOUT_MS (AC_PrecLand_StateMachine)


@dataclass(frozen=True)
class ArduPilotPrecLandParams:
    """ArduPilot's PLND_* parameters, with ArduPilot's defaults (AC_PrecLand.cpp var_info)."""

    enabled: int = 0  # PLND_ENABLED
    type: int = 0  # PLND_TYPE: 1 MAVLink (a companion computer)
    xy_dist_max_m: float = 2.5  # PLND_XY_DIST_MAX: no descent while the target is farther
    strict: int = 1  # PLND_STRICT: 0 land vertically, 1 retry, 2 hover
    ret_max: int = 4  # PLND_RET_MAX
    timeout_s: float = 4.0  # PLND_TIMEOUT: descend this long after losing it, then retry
    ret_behave: int = 0  # PLND_RET_BEHAVE: 0 back to where it saw it, 1 to the target
    alt_min_m: float = 0.75  # PLND_ALT_MIN (needs a rangefinder)
    alt_max_m: float = 8.0  # PLND_ALT_MAX (needs a rangefinder)

    def __post_init__(self) -> None:
        if self.strict not in (0, 1, 2) or self.ret_behave not in (0, 1):
            raise ValueError("PLND_STRICT is 0, 1 or 2; PLND_RET_BEHAVE 0 or 1")
        if min(self.xy_dist_max_m, self.ret_max, self.timeout_s, self.alt_min_m,
               self.alt_max_m) < 0:
            raise ValueError("PLND_* parameters must be >= 0")

    @property
    def mavlink(self) -> bool:
        """LANDING_TARGET is used: PLND_ENABLED 1, PLND_TYPE 1."""
        return self.enabled == 1 and self.type == 1


class ArduPilotState(enum.Enum):
    FOUND = "target found"
    DESCEND = "descending without target"
    RETRY = "retrying"
    RETRY_DESCEND = "retry: descending to where it saw the target"
    FAILSAFE = "failsafe"


class ArduPilotPrecisionLanding:
    """A :class:`~simbridge.autopilot.precland.PrecisionLanding` as ArduPilot flies it."""

    def __init__(self, params: ArduPilotPrecLandParams | None = None) -> None:
        self.params = params or ArduPilotPrecLandParams()
        self.targets = LandingTargets()
        self.state = ArduPilotState.DESCEND
        self._acquired = False
        self._seen_from: Vec3 = (0.0, 0.0, 0.0)  # the vehicle when it last had the target
        self._retries = 0
        self._since_s = 0.0
        self._goal: Vec3 = (0.0, 0.0, 0.0)

    def set(self, **changes: Any) -> None:
        """A parameter changed (PARAM_SET)."""
        self.params = replace(self.params, **changes)

    def state_name(self) -> str:
        return self.state.value

    def start(self, t_s: float, est: KinematicState) -> None:
        self._retries = 0
        self._enter(t_s, ArduPilotState.DESCEND)

    def _enter(self, t_s: float, state: ArduPilotState) -> None:
        self.state, self._since_s = state, t_s

    def guide(self, t_s: float, est: KinematicState, sp: Setpoints, say: Say) -> None:
        p, pos = self.params, self.targets.position
        if self.targets.take_new():  # where the vehicle was when it last saw the target
            self._seen_from = (est.n_m, est.e_m, est.d_m)
        acquired = pos is not None and self.targets.age_s(t_s) <= _ACQUIRED_S
        if acquired != self._acquired:
            self._acquired = acquired
            say(t_s, Severity.INFO if acquired else Severity.CRITICAL,
                "PrecLand: Target Found" if acquired else "PrecLand: Target Lost")
        if acquired:
            assert pos is not None
            far = p.xy_dist_max_m > 0 and horizontal_distance_m(est, pos[:2]) > p.xy_dist_max_m
            sp.land_ne, sp.land_hold_d = (pos[0], pos[1]), est.d_m if far else None
            self._enter(t_s, ArduPilotState.FOUND)
            return
        if pos is None or p.alt_min_m > 0 or p.alt_max_m > 0 or p.strict == 0:
            # never seen, or "out of range" without a rangefinder, or not strict: descend here
            if self.state is not ArduPilotState.DESCEND:
                sp.land_ne, sp.land_hold_d = (est.n_m, est.e_m), None
                self._enter(t_s, ArduPilotState.DESCEND)
            return
        self._lost(t_s, est, sp, say, pos)

    def _lost(self, t_s: float, est: KinematicState, sp: Setpoints, say: Say, pos: Vec3) -> None:
        """PLND_STRICT 1 or 2, with the target lost: descend, retry, then the failsafe."""
        p, s = self.params, self.state
        if s is ArduPilotState.FOUND:
            self._enter(t_s, ArduPilotState.DESCEND)
        elif s is ArduPilotState.DESCEND and self.targets.age_s(t_s) >= p.timeout_s:
            if p.ret_max == 0 or self._retries >= p.ret_max:
                self._failsafe(t_s, sp, say)
                return
            self._retries += 1
            say(t_s, Severity.INFO, "PrecLand: Retrying")
            back = self._seen_from if p.ret_behave == 0 else (pos[0], pos[1], self._seen_from[2])
            self._goal = (back[0], back[1], back[2] - _RETRY_UP_M)
            self._enter(t_s, ArduPilotState.RETRY)
        if self.state is ArduPilotState.RETRY:
            g = self._goal
            sp.land_ne, sp.land_hold_d = (g[0], g[1]), g[2]
            off = (g[0] - est.n_m, g[1] - est.e_m, g[2] - est.d_m)
            if sum(v * v for v in off) < _RETRY_REACHED_M**2:
                self._enter(t_s, ArduPilotState.RETRY_DESCEND)
        elif self.state is ArduPilotState.RETRY_DESCEND:
            sp.land_hold_d = self._goal[2] + _RETRY_UP_M
            if abs(est.d_m - sp.land_hold_d) < _RETRY_REACHED_M:
                say(t_s, Severity.INFO, "PrecLand: Retry Completed")
                self._failsafe(t_s, sp, say)
        elif self.state is ArduPilotState.FAILSAFE:
            held = t_s - self._since_s
            if p.strict == 1 and held >= _FAILSAFE_HOLD_S:
                sp.land_hold_d = None  # hold done: descend where it is

    def _failsafe(self, t_s: float, sp: Setpoints, say: Say) -> None:
        say(t_s, Severity.INFO, "PrecLand: Failsafe Measures")
        sp.land_hold_d = sp.descend_d
        self._enter(t_s, ArduPilotState.FAILSAFE)
