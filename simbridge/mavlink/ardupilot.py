"""The ArduPilot Copter persona: what a companion sees from ArduCopter SITL (4.5).

Heartbeat: type QUADROTOR, autopilot ARDUPILOTMEGA, custom_mode = the Copter mode number,
system_status STANDBY on the ground, ACTIVE flying, CRITICAL in a failsafe. Modes and the
Autopilot's:

    GUIDED 4 <-> OFFBOARD      LAND 9 <-> LAND
    STABILIZE 0, ALT_HOLD 2, LOITER 5, POSHOLD 16, BRAKE 17 -> HOLD (no sticks: all hold still)

Other modes (AUTO, RTL, ...) answer FAILED, as ArduPilot answers a mode it cannot enter. The
sequence a companion flies: GUIDED, arm, NAV_TAKEOFF with p7 = altitude (m above home; FAILED
unless armed, landed, in GUIDED), position targets (ignored outside GUIDED; frames LOCAL_NED,
LOCAL_OFFSET_NED, BODY_NED, BODY_OFFSET_NED; any other frame stops the vehicle), NAV_LAND.
ArduPilot boots in STABILIZE and, like ArduCopter (SRx_* defaults 0), streams nothing but
HEARTBEAT until a client asks with REQUEST_DATA_STREAM or SET_MESSAGE_INTERVAL (MAVProxy and
Mission Planner do at connect); ``initial_stream_rate_hz`` changes that for lazy clients.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping

from pymavlink.dialects.v20 import all as mavlink2

from simbridge.autopilot.autopilot import Autopilot
from simbridge.autopilot.modes import CommandResult, FlightMode, LandedState, Severity
from simbridge.autopilot.precland_ardupilot import ArduPilotPrecisionLanding
from simbridge.mavlink import messages
from simbridge.mavlink.geo import Home
from simbridge.mavlink.messages import Message, Reply
from simbridge.mavlink.params import INT8, INT16, INT32, REAL32, Param, ParamEncoding, ParamTable
from simbridge.mavlink.persona import Persona
from simbridge.mavlink.stack import CommandArgs, PersonaContext
from simbridge.mavlink.streams import DATA_STREAM_GROUPS

M = mavlink2

STABILIZE, ALT_HOLD, AUTO, GUIDED, LOITER, RTL, LAND, POSHOLD, BRAKE, SMART_RTL = (
    0, 2, 3, 4, 5, 6, 9, 16, 17, 21,
)
HOLD_MODES = frozenset({STABILIZE, ALT_HOLD, LOITER, POSHOLD, BRAKE})
_GUIDED_FLAG_MODES = frozenset({AUTO, GUIDED, LOITER, RTL, POSHOLD, BRAKE, SMART_RTL, 7, 19, 23})
MODE_NAMES = {v: k[len("COPTER_MODE_"):] for k, v in vars(mavlink2).items()
              if k.startswith("COPTER_MODE_") and k != "COPTER_MODE_ENUM_END"}
_PILOT_MODES = {"loiter": LOITER, "land": LAND, "althold": ALT_HOLD, "poshold": POSHOLD,
                "stabilize": STABILIZE, "brake": BRAKE}  # what a pilot's mode switch picks
COPTER_VERSION = (4, 5, 7)  # the ArduCopter release whose behaviour this persona follows
FORCE_ARM_MAGIC = 2989  # ArduPilot's force arm/disarm magic number
CAPABILITIES = (
    M.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | M.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
    | M.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
    | M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST
)


def mode_name(mode: int) -> str:
    return str(MODE_NAMES.get(mode, f"mode {mode}"))


def _accepted_or_failed(r: CommandResult) -> int:
    """ArduPilot answers FAILED to whatever it does not accept."""
    return CommandResult.ACCEPTED if r is CommandResult.ACCEPTED else CommandResult.FAILED


def ardupilot_persona(
    autopilot: Autopilot, home: Home | None = None, sysid: int = 1,
    unix_time_at_start_s: float = 0.0, initial_stream_rate_hz: float = 0.0,
) -> Persona:  # fmt: skip
    """A persona that speaks as ArduPilot Copter for ``autopilot``."""
    stack = ArduPilotStack(initial_stream_rate_hz)
    return Persona(stack, autopilot, home, sysid, unix_time_at_start_s)


class ArduPilotStack:
    """ArduPilot Copter (see the module docstring); a
    :class:`~simbridge.mavlink.stack.FlightStack`. ``initial_stream_rate_hz`` > 0 streams every
    message at that rate on a fresh link."""

    name = "ardupilot"
    mav_autopilot = M.MAV_AUTOPILOT_ARDUPILOTMEGA
    param_encoding = ParamEncoding.C_CAST
    force_disarm_magic = FORCE_ARM_MAGIC
    set_position_frames = frozenset({
        M.MAV_FRAME_LOCAL_NED, M.MAV_FRAME_LOCAL_OFFSET_NED, M.MAV_FRAME_BODY_NED,
        M.MAV_FRAME_BODY_OFFSET_NED,
    })
    velocity_per_axis = False
    heartbeat_on_change = True  # ArduPilot sends one at once on a mode change
    truth_message_id = M.MAVLINK_MSG_ID_SIM_STATE  # SITL's ground truth

    def __init__(self, initial_stream_rate_hz: float = 0.0) -> None:
        self._hold_mode = STABILIZE  # ArduCopter boots in STABILIZE
        self._initial_rate = initial_stream_rate_hz
        self._precland = ArduPilotPrecisionLanding()
        self._frame_said = False  # "Plnd: Frame not supported" is said once

    def make_precland(self, ap: Autopilot) -> ArduPilotPrecisionLanding:
        return self._precland

    def make_params(self, ap: Autopilot, sysid: int) -> ParamTable:
        r = ap.rules
        delay = r.disarm_after_land_s if r.disarm_after_land_s is not None else 0.0
        ctl = ap.controller.params
        pl = self._precland
        prec = pl.params

        def plnd(field: str, choices: tuple[float, ...] | float) -> Callable[[float], None]:
            def apply(v: float) -> None:  # a tuple: the values allowed; a number: the top
                ok = v in choices if isinstance(choices, tuple) else 0.0 <= v <= choices
                if not ok:
                    raise ValueError(f"{field} {v} not allowed")
                whole = field not in ("xy_dist_max_m", "timeout_s", "alt_min_m", "alt_max_m")
                pl.set(**{field: round(v) if whole else v})
            return apply

        return ParamTable(
            [
                Param("DISARM_DELAY", round(delay), INT8),
                Param("LAND_SPEED", round(r.land_speed_m_s * 100), INT16),  # cm/s
                Param("WPNAV_SPEED", ctl.xy_speed_max_m_s * 100),  # cm/s
                Param("WPNAV_SPEED_UP", r.takeoff_speed_m_s * 100),  # cm/s
                Param("WPNAV_SPEED_DN", ctl.z_speed_down_max_m_s * 100),  # cm/s
                Param("ANGLE_MAX", round(math.degrees(ctl.tilt_max_rad) * 100), INT16),  # cdeg
                Param("GUID_TIMEOUT", r.feed_forward_timeout_s or 0.0, REAL32),  # a target's
                # velocity only: its position stays
                Param("PILOT_TKOFF_ALT", 0.0),
                Param("RTL_ALT", 1500, INT32),  # cm; RTL is not simulated
                Param("FS_GCS_ENABLE", 0, INT8),
                Param("ARMING_CHECK", 1, INT32),
                Param("FRAME_CLASS", 1, INT8),  # quad
                Param("FRAME_TYPE", 1, INT8),  # X
                Param("PLND_ENABLED", prec.enabled, INT8, plnd("enabled", (0, 1))),
                Param("PLND_TYPE", prec.type, INT8, plnd("type", (0, 1, 2, 3, 4))),
                Param("PLND_XY_DIST_MAX", prec.xy_dist_max_m, REAL32, plnd("xy_dist_max_m", 10)),
                Param("PLND_STRICT", prec.strict, INT8, plnd("strict", (0, 1, 2))),
                Param("PLND_RET_MAX", prec.ret_max, INT8, plnd("ret_max", 10)),
                Param("PLND_TIMEOUT", prec.timeout_s, REAL32, plnd("timeout_s", 20)),
                Param("PLND_RET_BEHAVE", prec.ret_behave, INT8, plnd("ret_behave", (0, 1))),
                Param("PLND_ALT_MIN", prec.alt_min_m, REAL32, plnd("alt_min_m", 5)),
                Param("PLND_ALT_MAX", prec.alt_max_m, REAL32, plnd("alt_max_m", 50)),
                Param("SYSID_THISMAV", sysid, INT16),
            ],
            self.param_encoding,
        )

    def default_rates_hz(self, profile: str) -> Mapping[int, float]:
        if self._initial_rate <= 0:
            return {}
        ids = {m for group in DATA_STREAM_GROUPS.values() for m in group}
        return dict.fromkeys(ids, self._initial_rate)

    # ------------------------------------------------------------ state encoding
    def custom_mode(self, ap: Autopilot) -> int:
        """The Copter mode number the autopilot's mode shows as."""
        mode = ap.mode
        if mode is FlightMode.LAND:
            return LAND
        if mode in (FlightMode.OFFBOARD, FlightMode.TAKEOFF):
            return GUIDED
        return self._hold_mode

    def heartbeat_fields(self, ap: Autopilot) -> tuple[int, int, int]:
        mode = self.custom_mode(ap)
        base = (
            M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            | M.MAV_MODE_FLAG_STABILIZE_ENABLED
            | M.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
            | (M.MAV_MODE_FLAG_GUIDED_ENABLED if mode in _GUIDED_FLAG_MODES else 0)
            | (M.MAV_MODE_FLAG_SAFETY_ARMED if ap.armed else 0)
        )
        if ap.failsafe_reason is not None:
            status = M.MAV_STATE_CRITICAL
        elif ap.landed_state is LandedState.ON_GROUND:
            status = M.MAV_STATE_STANDBY
        else:
            status = M.MAV_STATE_ACTIVE
        return base, mode, status

    def autopilot_version(self, sysid: int) -> Message:
        return messages.autopilot_version(CAPABILITIES, COPTER_VERSION, sysid)

    # ------------------------------------------------------------ modes
    def _switch(self, p: PersonaContext, t_s: float, mode: int) -> int:
        ap = p.ap
        if mode == GUIDED:
            return _accepted_or_failed(ap.set_mode(t_s, FlightMode.OFFBOARD))
        if mode == LAND:
            return self.land(p, t_s)
        if mode in HOLD_MODES:
            r = ap.set_mode(t_s, FlightMode.HOLD)
            if r is CommandResult.ACCEPTED:
                self._hold_mode = mode
            return _accepted_or_failed(r)
        p.say(t_s, Severity.WARNING,
              f"Flight mode change failed: {mode_name(mode)} is not simulated by simbridge")
        return CommandResult.FAILED

    def set_mode_command(self, p: PersonaContext, t_s: float, c: CommandArgs) -> int:
        return self._switch(p, t_s, round(c.p(2)))

    def set_mode_message(self, p: PersonaContext, t_s: float, msg: Message, reply: Reply) -> None:
        if msg.target_system not in (0, p.sysid):
            return
        code = self._switch(p, t_s, int(msg.custom_mode))
        reply(M.MAVLink_command_ack_message(M.MAVLINK_MSG_ID_SET_MODE, code, 0, 0,
                                            msg.get_srcSystem(), msg.get_srcComponent()))

    def pilot_modes(self) -> tuple[str, ...]:
        return tuple(_PILOT_MODES)

    def pilot_switch(self, p: PersonaContext, t_s: float, name: str) -> int:
        return self._switch(p, t_s, _PILOT_MODES[name])

    def land(self, p: PersonaContext, t_s: float) -> int:
        """LAND; with PLND_ENABLED 1 and PLND_TYPE 1 it lands on the landing targets."""
        if self._precland.params.mavlink:
            return _accepted_or_failed(p.ap.precision_land(t_s))
        return _accepted_or_failed(p.ap.land(t_s))

    def landing_target(self, p: PersonaContext, t_s: float, msg: Message) -> None:
        """BODY_FRD or LOCAL_FRD only; x, y, z over ``distance`` when position_valid, else
        the angles' line of sight, at ``distance`` (or, without one, down to the floor)."""
        if not self._precland.params.mavlink:
            return
        if msg.frame not in (M.MAV_FRAME_BODY_FRD, M.MAV_FRAME_LOCAL_FRD):
            if not self._frame_said:
                self._frame_said = True
                p.say(t_s, Severity.INFO, "Plnd: Frame not supported")
            return
        if msg.position_valid == 1:
            if not msg.distance > 0:
                return  # ArduPilot drops it
            los = (float(msg.x), float(msg.y), float(msg.z))
        else:
            los = (-math.tan(msg.angle_y), math.tan(msg.angle_x), 1.0)
        tel = p.ap.telemetry()
        if msg.frame == M.MAV_FRAME_BODY_FRD:
            r = tel.rotation_body_to_ned
        else:  # LOCAL_FRD: turned with the heading only
            c, s = math.cos(tel.yaw_rad), math.sin(tel.yaw_rad)
            r = ((c, -s, 0.0), (s, c, 0.0), (0.0, 0.0, 1.0))
        ned = [sum(r[i][j] * los[j] for j in range(3)) for i in range(3)]
        norm = math.sqrt(sum(v * v for v in ned))
        if not (math.isfinite(norm) and norm > 0 and ned[2] > 0):
            return
        scale = (msg.distance / norm if msg.distance > 0
                 else -tel.position_ned_m[2] / ned[2])  # no distance: down to the floor
        n, e, d = tel.position_ned_m
        self._precland.targets.observe(t_s, (n + ned[0] * scale, e + ned[1] * scale,
                                             d + ned[2] * scale))

    def asks_to_land(self, c: CommandArgs) -> bool:
        return round(c.p(2)) == LAND

    # ------------------------------------------------------------ arming, take-off
    def arm_result(self, r: CommandResult) -> int:
        return _accepted_or_failed(r)

    def arm_refusal(self, p: PersonaContext, t_s: float) -> int | None:
        if not p.ap.armed and self.custom_mode(p.ap) == LAND:
            p.say(t_s, Severity.CRITICAL, "Arm: Mode not armable")
            return CommandResult.FAILED
        return None

    def takeoff_command(self, p: PersonaContext, t_s: float, c: CommandArgs) -> int:
        alt = c.p(7)  # metres above home (COMMAND_INT: in c.frame, relative frames assumed)
        if not math.isfinite(alt) or alt <= -p.ap.telemetry().position_ned_m[2]:
            p.say(t_s, Severity.WARNING, f"Takeoff failed: altitude {alt} m is not above us")
            return CommandResult.FAILED
        return p.ap.takeoff(t_s, alt)

    # ------------------------------------------------------------ targets
    def accepts_targets(self, ap: Autopilot) -> bool:
        return self.custom_mode(ap) == GUIDED  # ArduPilot ignores them outside guided modes

    def after_bad_target(self, p: PersonaContext, t_s: float) -> None:
        ap = p.ap
        if ap.mode is FlightMode.OFFBOARD:  # ArduPilot: an invalid target stops the vehicle
            n, e, d = ap.telemetry().position_ned_m
            ap.set_position_target(t_s, n, e, min(d, 0.0), None)
