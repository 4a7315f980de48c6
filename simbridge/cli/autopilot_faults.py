"""The autopilot-fault options of ``simbridge serve``: ``--autopilot-fault``,
``--refuse-command`` and ``--ignore-command`` (docs/mavlink.md, "Autopilot faults on purpose").

:func:`add_autopilot_fault_arguments` fills a parser; :func:`fault_injection` turns the parsed
options into the persona's :class:`~simbridge.mavlink.fault_injection.FaultInjection`, raising
ValueError for a mode the persona's pilot cannot pick.
"""

from __future__ import annotations

import argparse

from simbridge.autopilot.faults import parse_autopilot_fault
from simbridge.cli.options import usage_type
from simbridge.mavlink.fault_injection import (
    COMMAND_NAMES,
    CommandFaults,
    FaultInjection,
    check_pilot_modes,
)
from simbridge.mavlink.stack import FlightStack


def add_autopilot_fault_arguments(parser: argparse.ArgumentParser) -> None:
    """The options (one group); defaults: no fault."""
    g = parser.add_argument_group(
        "autopilot faults (on purpose)",
        "START counts seconds from the vehicle's first arming.")
    g.add_argument(
        "--autopilot-fault", metavar="KIND:START[:VALUE]", action="append", default=[],
        type=usage_type(parse_autopilot_fault),
        help="repeatable. mode:START:NAME a pilot switches the mode (px4: hold, position, "
        "land; ardupilot: loiter, land, althold, poshold, stabilize, brake); "
        "estimate-lost:START:S no local position estimate for S seconds (no "
        "LOCAL_POSITION_NED; the autopilot's failsafe lands); estimate-jump:START:M the "
        "estimate jumps M metres north and stays offset; low-battery:START the battery reads "
        "critical and the battery failsafe lands; reboot:START:S the autopilot is silent for S "
        "seconds, its motors stopped, then boots again disarmed%(default).0s")
    g.add_argument("--refuse-command", metavar="NAME", action="append", default=[],
                   choices=COMMAND_NAMES,
                   help="answer this command DENIED; repeatable. arm: an arming request; "
                   "takeoff: NAV_TAKEOFF; land: NAV_LAND or a switch to the land mode; mode: "
                   "every DO_SET_MODE%(default).0s")
    g.add_argument("--drop-landing-target-after", metavar="N", type=int, default=None,
                   help="in a precision landing the autopilot hears the first N LANDING_TARGET "
                   "messages and no more (targets that stop mid-descent; 0: none after the "
                   "landing began)%(default).0s")
    g.add_argument("--ignore-command", metavar="NAME", action="append", default=[],
                   choices=COMMAND_NAMES,
                   help="never answer this command (names as --refuse-command); "
                   "repeatable%(default).0s")


def fault_injection(args: argparse.Namespace, stack: FlightStack) -> FaultInjection:
    """The faults the options ask for, checked against ``stack``'s modes."""
    check_pilot_modes(stack, args.autopilot_fault)
    commands = CommandFaults(frozenset(args.refuse_command), frozenset(args.ignore_command))
    injection = FaultInjection(args.autopilot_fault, commands)
    if args.drop_landing_target_after is not None:
        if args.drop_landing_target_after < 0:
            raise ValueError("--drop-landing-target-after must be >= 0")
        injection.landing_targets_kept = args.drop_landing_target_after
    return injection
