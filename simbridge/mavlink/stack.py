"""What differs between flight stacks, as hooks the persona calls: a :class:`FlightStack` (PX4 in
:mod:`.px4`, ArduPilot Copter in :mod:`.ardupilot`) encodes the heartbeat, switches modes,
takes off, names the parameters and sets the default stream rates. Hooks get the persona as a
:class:`PersonaContext`: the autopilot, home, system id, parameters and STATUSTEXT."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Protocol

from simbridge.autopilot.autopilot import Autopilot
from simbridge.autopilot.modes import CommandResult, Severity
from simbridge.autopilot.precland import PrecisionLanding
from simbridge.mavlink.geo import Home
from simbridge.mavlink.messages import Message, Reply
from simbridge.mavlink.params import ParamEncoding, ParamTable

MAX_MESSAGE_ID = 0xFFFFFF  # MAVLink 2 message ids are 24 bits


@dataclass(frozen=True)
class CommandArgs:
    """A COMMAND_LONG or COMMAND_INT, its seven parameters as floats (x, y as given)."""

    command: int
    params: tuple[float, float, float, float, float, float, float]
    frame: int | None  # COMMAND_INT only
    src_system: int
    src_component: int
    link_name: str  # the link it came in on (message intervals are per link)

    def p(self, k: int) -> float:
        """Parameter ``k`` (1-based, as the MAVLink spec numbers them)."""
        return self.params[k - 1]

    def message_id(self, k: int) -> int:
        """Parameter ``k`` read as a MAVLink message id (24 bits); ValueError if it is none."""
        value = round(self.p(k))  # ValueError / OverflowError for NaN and infinities
        if not 0 <= value <= MAX_MESSAGE_ID:
            raise ValueError(f"message id {value} not in 0..{MAX_MESSAGE_ID}")
        return value


class PersonaContext(Protocol):
    """What a stack's hook may use of the persona calling it."""

    ap: Autopilot
    home: Home
    sysid: int
    params: ParamTable

    def say(self, t_s: float, severity: Severity | int, text: str, repeat: bool = False) -> None:
        """Queue a STATUSTEXT."""


class FlightStack(Protocol):
    """One flight stack's behaviour on MAVLink (see the module docstring)."""

    name: str
    mav_autopilot: int
    param_encoding: ParamEncoding
    force_disarm_magic: int  # COMPONENT_ARM_DISARM p2 that forces a disarm
    set_position_frames: frozenset[int]  # SET_POSITION_TARGET_LOCAL_NED frames flown
    velocity_per_axis: bool  # its type_mask's velocity bits read one by one (PX4), or all three
    # or none (ArduPilot) (simbridge.mavlink.position_target)
    truth_message_id: int  # the ground truth its SITL streams when asked (docs/sitl.md)
    heartbeat_on_change: bool  # a HEARTBEAT at once on a mode or arming change (ArduPilot), or
    # only the 1 Hz one (PX4) (docs/mavlink.md, 'Waiting for the estimator')

    def make_precland(self, ap: Autopilot) -> PrecisionLanding:
        """The stack's precision landing (built once, before the parameters that tune it)."""

    def make_params(self, ap: Autopilot, sysid: int) -> ParamTable:
        """The parameter table (built once, with the persona)."""

    def default_rates_hz(self, profile: str) -> Mapping[int, float]:
        """The stream rates a fresh link gets (``profile`` names the link's kind)."""

    def heartbeat_fields(self, ap: Autopilot) -> tuple[int, int, int]:
        """(base_mode, custom_mode, system_status) for the HEARTBEAT."""

    def autopilot_version(self, sysid: int) -> Message:
        """AUTOPILOT_VERSION."""

    def set_mode_command(self, p: PersonaContext, t_s: float, c: CommandArgs) -> int:
        """DO_SET_MODE: the MAV_RESULT."""

    def set_mode_message(self, p: PersonaContext, t_s: float, msg: Message, reply: Reply) -> None:
        """SET_MODE (acknowledged as the stack does)."""

    def takeoff_command(self, p: PersonaContext, t_s: float, c: CommandArgs) -> int:
        """NAV_TAKEOFF: the MAV_RESULT."""

    def arm_refusal(self, p: PersonaContext, t_s: float) -> int | None:
        """A MAV_RESULT refusing an arm request before the autopilot is asked, or None."""

    def arm_result(self, r: CommandResult) -> int:
        """The stack's own MAV_RESULT for the autopilot's arming or disarming outcome."""

    def pilot_modes(self) -> tuple[str, ...]:
        """The modes a pilot's switch can pick (``--autopilot-fault mode:START:NAME``)."""

    def pilot_switch(self, p: PersonaContext, t_s: float, name: str) -> int:
        """A pilot flips the mode switch to ``name`` (one of :meth:`pilot_modes`): the result."""

    def land(self, p: PersonaContext, t_s: float) -> int:
        """NAV_LAND (and the land mode): the MAV_RESULT."""

    def landing_target(self, p: PersonaContext, t_s: float, msg: Message) -> None:
        """A LANDING_TARGET, for the precision landing (docs/mavlink.md)."""

    def asks_to_land(self, c: CommandArgs) -> bool:
        """Whether a DO_SET_MODE asks for the stack's land mode."""

    def accepts_targets(self, ap: Autopilot) -> bool:
        """Whether position targets are flown now (else ignored)."""

    def after_bad_target(self, p: PersonaContext, t_s: float) -> None:
        """What the stack does after a position target it cannot fly (already reported)."""
