"""Autopilot faults on purpose, as the persona plays them (docs/mavlink.md, "Autopilot faults on
purpose").

:class:`CommandFaults` answers some commands DENIED or never (``--refuse-command``,
``--ignore-command``): ``arm`` is an arming request, ``takeoff`` NAV_TAKEOFF, ``land`` every
way to ask for a landing (NAV_LAND, DO_SET_MODE to the land mode), ``mode`` every DO_SET_MODE.
:class:`FaultInjection` plays a :class:`~simbridge.autopilot.faults.FaultSchedule` on the
autopilot and the persona: a pilot's mode switch, the position estimate lost (no
LOCAL_POSITION_NED; the autopilot's failsafe lands, as PX4 and ArduPilot do without a position),
the estimate jumping, the battery failsafe, a reboot (silent, motors stopped, then freshly
booted and disarmed). Both are pure: the persona calls them with its time.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable
from dataclasses import dataclass

from pymavlink.dialects.v20 import all as mavlink2

from simbridge.autopilot.faults import AutopilotFault, FaultSchedule
from simbridge.autopilot.modes import CommandResult, FlightMode, Severity
from simbridge.mavlink.stack import CommandArgs, FlightStack, PersonaContext

M = mavlink2
log = logging.getLogger(__name__)

COMMAND_NAMES = ("arm", "takeoff", "land", "mode")
IGNORE = -1  # "answer": never acknowledged
# What is not sent while the position estimate is lost (PX4 stops publishing it; so does ArduPilot)
POSITION_MESSAGES = frozenset({M.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
                               M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT})
ESTIMATE_LOST_TEXT = "Failsafe: no local position estimate, landing"
LOW_BATTERY_TEXT = "Battery failsafe: critical battery level, landing"


@dataclass(frozen=True)
class CommandFaults:
    """Commands (by :data:`COMMAND_NAMES`) answered DENIED, and those never answered."""

    refuse: frozenset[str] = frozenset()
    ignore: frozenset[str] = frozenset()

    def __post_init__(self) -> None:
        bad = sorted((self.refuse | self.ignore) - set(COMMAND_NAMES))
        if bad:
            raise ValueError(f"unknown command {bad[0]!r} (one of {', '.join(COMMAND_NAMES)})")

    def answer(self, stack: FlightStack, c: CommandArgs) -> int | None:
        """DENIED or :data:`IGNORE` for a faulty command; None: answer it as usual."""
        if not (self.refuse or self.ignore):
            return None
        names = set(_names(stack, c))
        if names & self.ignore:
            return IGNORE
        if names & self.refuse:
            return CommandResult.DENIED
        return None


def _names(stack: FlightStack, c: CommandArgs) -> Iterable[str]:
    if c.command == M.MAV_CMD_COMPONENT_ARM_DISARM and c.p(1) == 1.0:
        yield "arm"
    elif c.command == M.MAV_CMD_NAV_TAKEOFF:
        yield "takeoff"
    elif c.command == M.MAV_CMD_NAV_LAND:
        yield "land"
    elif c.command == M.MAV_CMD_DO_SET_MODE:
        yield "mode"
        try:
            if stack.asks_to_land(c):
                yield "land"
        except (ValueError, OverflowError):  # a mode no stack has: the handler answers FAILED
            return


def check_pilot_modes(stack: FlightStack, faults: Iterable[AutopilotFault]) -> None:
    """ValueError for a ``mode`` fault naming a mode this stack's pilot cannot pick."""
    known = stack.pilot_modes()
    for f in faults:
        if f.kind == "mode" and f.mode not in known:
            raise ValueError(f"--autopilot-fault mode: {f.mode!r} is not a {stack.name} mode "
                             f"a pilot can switch to (one of {', '.join(known)})")


class FaultInjection:
    """Plays autopilot faults on the persona (see the module docstring)."""

    def __init__(self, faults: Iterable[AutopilotFault],
                 commands: CommandFaults = CommandFaults()) -> None:
        self.schedule = FaultSchedule(tuple(faults))
        self.commands = commands
        self.rebooted = False  # a reboot began since the persona last asked
        self.landing_targets_kept: int | None = None  # LANDING_TARGETs heard in a precision
        # landing before the rest are dropped (serve --drop-landing-target-after); None: all
        self.landing_targets = 0

    def keeps_landing_target(self, precision_landing: bool) -> bool:
        """Count a LANDING_TARGET that came during a precision landing; whether the autopilot
        hears it (those before the landing always are)."""
        kept = self.landing_targets_kept
        if kept is None or not precision_landing:
            return True
        self.landing_targets += 1
        if self.landing_targets == kept + 1:
            log.warning("LANDING_TARGET dropped from the %d-th of the precision landing on "
                        "(--drop-landing-target-after)", kept + 1)
        return self.landing_targets <= kept

    def step(self, p: PersonaContext, stack: FlightStack, t_s: float) -> None:
        """Start the faults due at ``t_s``."""
        ap = p.ap
        for f in self.schedule.step(t_s, ap.armed):
            if f.kind == "mode":
                assert f.mode is not None
                p.say(t_s, Severity.NOTICE, f"Pilot switched the mode to {f.mode}")
                stack.pilot_switch(p, t_s, f.mode)
            elif f.kind == "estimate-lost":
                ap.failsafe(t_s, "local position estimate lost", ESTIMATE_LOST_TEXT, land=True)
            elif f.kind == "estimate-jump":
                assert f.amount is not None
                ap.shift_estimate(f.amount)
            elif f.kind == "low-battery":
                ap.failsafe(t_s, "battery critical", LOW_BATTERY_TEXT, land=True)
            elif f.kind == "reboot":  # the motors stop; what boots again is disarmed, holding
                ap.disarm(t_s, force=True)
                ap.set_mode(t_s, FlightMode.HOLD)
                self.rebooted = True

    def silent(self, t_s: float) -> bool:
        """Rebooting: the autopilot neither sends nor hears anything."""
        return self.schedule.active("reboot", t_s)

    def withholds(self, msg_id: int, t_s: float) -> bool:
        """Whether telemetry message ``msg_id`` is not sent now (no position estimate)."""
        return msg_id in POSITION_MESSAGES and self.schedule.active("estimate-lost", t_s)

    def battery_low(self, t_s: float) -> bool:
        return self.schedule.active("low-battery", t_s)
