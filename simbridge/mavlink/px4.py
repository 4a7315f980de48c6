"""The PX4 persona (simbridge's default): what a companion sees from PX4 SITL (around v1.14).

Heartbeat: type QUADROTOR, autopilot PX4, base_mode CUSTOM_MODE_ENABLED (+ SAFETY_ARMED),
custom_mode = (main << 16) | (sub << 24). Modes and the Autopilot's:

    AUTO.LOITER 50593792  <-> HOLD       AUTO.TAKEOFF 33816576 <-> TAKEOFF
    OFFBOARD    393216    <-> OFFBOARD   AUTO.LAND   100925440 <-> LAND

DO_SET_MODE (p1 base_mode, p2 main, p3 sub) and SET_MODE switch among those; any other mode, and
an OFFBOARD request without a prior setpoint stream, answers TEMPORARILY_REJECTED with a
STATUSTEXT. NAV_TAKEOFF flies to MIS_TAKEOFF_ALT (p7, when given, is AMSL and raised to at least
that, as PX4's navigator does). Streams: PX4's "onboard" mode rates on offboard-API links, its
"normal" mode rates on GCS links (src/modules/mavlink/mavlink_main.cpp,
configure_streams_to_default), for the messages simbridge produces.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping

from pymavlink.dialects.v20 import all as mavlink2

from simbridge.autopilot.autopilot import Autopilot
from simbridge.autopilot.modes import CommandResult, FlightMode, Severity
from simbridge.autopilot.precland_px4 import Px4PrecisionLanding
from simbridge.mavlink import messages
from simbridge.mavlink.geo import Home
from simbridge.mavlink.messages import Message, Reply
from simbridge.mavlink.params import INT32, REAL32, Param, ParamEncoding, ParamTable
from simbridge.mavlink.persona import Persona
from simbridge.mavlink.stack import CommandArgs, PersonaContext

M = mavlink2

MAIN_MANUAL, MAIN_ALTCTL, MAIN_POSCTL, MAIN_AUTO, MAIN_ACRO, MAIN_OFFBOARD = 1, 2, 3, 4, 5, 6
SUB_READY, SUB_TAKEOFF, SUB_LOITER, SUB_MISSION, SUB_RTL, SUB_LAND = 1, 2, 3, 4, 5, 6
SUB_PRECLAND = 9
PX4_VERSION = (1, 14, 0)  # the PX4 release this persona follows (docs/mavlink.md)

_MAIN_NAMES = {1: "Manual", 2: "Altitude", 3: "Position", 4: "Auto", 5: "Acro", 6: "Offboard",
               7: "Stabilized", 8: "Rattitude"}
_SUB_NAMES = {1: "Ready", 2: "Takeoff", 3: "Hold", 4: "Mission", 5: "Return", 6: "Land",
              7: "RTGS", 8: "Follow target", 9: "Precision land"}


def custom_mode(main: int, sub: int = 0) -> int:
    """PX4's custom_mode word."""
    return (main << 16) | (sub << 24)


MODE_OF = {
    FlightMode.HOLD: custom_mode(MAIN_AUTO, SUB_LOITER),
    FlightMode.TAKEOFF: custom_mode(MAIN_AUTO, SUB_TAKEOFF),
    FlightMode.OFFBOARD: custom_mode(MAIN_OFFBOARD),
    FlightMode.LAND: custom_mode(MAIN_AUTO, SUB_LAND),
}

ONBOARD_RATES_HZ: Mapping[int, float] = {  # PX4 MAVLINK_MODE_ONBOARD
    M.MAVLINK_MSG_ID_TIMESYNC: 10.0,
    M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 30.0,
    M.MAVLINK_MSG_ID_ATTITUDE: 100.0,
    M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 50.0,
    M.MAVLINK_MSG_ID_BATTERY_STATUS: 0.5,
    M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 5.0,
    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 50.0,
    M.MAVLINK_MSG_ID_GPS_RAW_INT: 5.0,  # "unlimited" in PX4: every GPS fix; SITL GPS is 5 Hz
    M.MAVLINK_MSG_ID_HOME_POSITION: 0.5,
    M.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED: 10.0,
    M.MAVLINK_MSG_ID_SYS_STATUS: 5.0,
    M.MAVLINK_MSG_ID_SYSTEM_TIME: 1.0,
    M.MAVLINK_MSG_ID_VFR_HUD: 10.0,
}
GCS_RATES_HZ: Mapping[int, float] = {  # PX4 MAVLINK_MODE_NORMAL
    M.MAVLINK_MSG_ID_ATTITUDE: 15.0,
    M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 10.0,
    M.MAVLINK_MSG_ID_BATTERY_STATUS: 0.5,
    M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 1.0,
    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 5.0,
    M.MAVLINK_MSG_ID_GPS_RAW_INT: 5.0,
    M.MAVLINK_MSG_ID_HOME_POSITION: 0.5,
    M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 1.0,
    M.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED: 1.5,
    M.MAVLINK_MSG_ID_SYS_STATUS: 1.0,
    M.MAVLINK_MSG_ID_VFR_HUD: 4.0,
}
CAPABILITIES = (  # docs/mavlink.md: what PX4 advertises and MAVSDK checks
    M.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | M.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
    | M.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
)
_PILOT_MODES = {"hold": (MAIN_AUTO, SUB_LOITER), "position": (MAIN_POSCTL, 0),
                "land": (MAIN_AUTO, SUB_LAND)}  # what a pilot's mode switch picks, by name
_OBL_ACTION = {FlightMode.HOLD: 0, FlightMode.LAND: 4}  # COM_OBL_RC_ACT: 0 position, 4 land


def px4_persona(
    autopilot: Autopilot, home: Home | None = None, sysid: int = 1,
    unix_time_at_start_s: float = 0.0,
) -> Persona:  # fmt: skip
    """A persona that speaks as PX4 for ``autopilot``."""
    return Persona(Px4Stack(), autopilot, home, sysid, unix_time_at_start_s)


class Px4Stack:
    """PX4 multicopter (see the module docstring), a
    :class:`~simbridge.mavlink.stack.FlightStack`."""

    name = "px4"
    mav_autopilot = M.MAV_AUTOPILOT_PX4
    param_encoding = ParamEncoding.BYTEWISE
    force_disarm_magic = 21196  # PX4/MAVSDK force-disarm magic number
    set_position_frames = frozenset({M.MAV_FRAME_LOCAL_NED, M.MAV_FRAME_BODY_NED})
    velocity_per_axis = True
    heartbeat_on_change = False  # PX4's HEARTBEAT is a constant 1 Hz
    truth_message_id = M.MAVLINK_MSG_ID_HIL_STATE_QUATERNION  # SIH's ground truth

    def __init__(self) -> None:
        self._hold_mode = MODE_OF[FlightMode.HOLD]  # shown while holding: AUTO.LOITER or
        # POSCTL (a pilot's switch to Position mode with the sticks centred holds still)
        self._precland = Px4PrecisionLanding(0.0)

    def make_precland(self, ap: Autopilot) -> Px4PrecisionLanding:
        self._precland = Px4PrecisionLanding(ap.home_ned_m[2])
        return self._precland

    def make_params(self, ap: Autopilot, sysid: int) -> ParamTable:
        r = ap.rules
        ctl = ap.controller.params

        def set_takeoff_alt(v: float) -> None:
            if not 0.1 <= v <= 10.0:
                raise ValueError("MIS_TAKEOFF_ALT out of 0.1..10 m")

        def opt(v: float | None) -> float:
            return -1.0 if v is None else float(v)

        pl = self._precland

        def pld(field: str, top: float) -> Callable[[float], None]:
            def apply(v: float) -> None:
                if not 0.0 <= v <= top:
                    raise ValueError(f"{field} out of 0..{top}")
                pl.set(**{field: round(v) if field == "max_srch" else v})
            return apply

        prec = pl.params

        return ParamTable(
            [
                Param("MIS_TAKEOFF_ALT", r.takeoff_altitude_m, REAL32, set_takeoff_alt),
                Param("COM_OF_LOSS_T", opt(r.offboard_loss_timeout_s)),
                Param("COM_OBL_RC_ACT", _OBL_ACTION[r.offboard_loss_action], INT32),
                Param("COM_DISARM_LAND", opt(r.disarm_after_land_s)),
                Param("COM_DISARM_PRFLT", opt(r.disarm_preflight_s)),
                Param("MPC_LAND_SPEED", r.land_speed_m_s),
                Param("MPC_TKO_SPEED", r.takeoff_speed_m_s),
                Param("MPC_XY_VEL_MAX", ctl.xy_speed_max_m_s),
                Param("MPC_Z_VEL_MAX_UP", ctl.z_speed_up_max_m_s),
                Param("MPC_Z_VEL_MAX_DN", ctl.z_speed_down_max_m_s),
                Param("MPC_TILTMAX_AIR", math.degrees(ctl.tilt_max_rad)),
                Param("PLD_BTOUT", prec.btout_s, REAL32, pld("btout_s", 50)),
                Param("PLD_HACC_RAD", prec.hacc_rad_m, REAL32, pld("hacc_rad_m", 10)),
                Param("PLD_FAPPR_ALT", prec.fappr_alt_m, REAL32, pld("fappr_alt_m", 10)),
                Param("PLD_SRCH_ALT", prec.srch_alt_m, REAL32, pld("srch_alt_m", 100)),
                Param("PLD_SRCH_TOUT", prec.srch_tout_s, REAL32, pld("srch_tout_s", 100)),
                Param("PLD_MAX_SRCH", prec.max_srch, INT32, pld("max_srch", 100)),
                Param("RTL_PLD_MD", 0, INT32),  # RTL's precision landing: none (PX4 default)
                Param("RTL_RETURN_ALT", 30.0),  # PX4 default; RTL is not simulated
                Param("NAV_DLL_ACT", 0, INT32),  # no data-link-loss action (PX4 default)
                Param("COM_RC_IN_MODE", 4, INT32),  # 4: RC disabled (there is no RC)
                Param("SYS_HITL", 0, INT32),
                Param("MAV_SYS_ID", sysid, INT32),
                Param("MAV_COMP_ID", 1, INT32),
            ],
            self.param_encoding,
        )

    def default_rates_hz(self, profile: str) -> Mapping[int, float]:
        return GCS_RATES_HZ if profile == "gcs" else ONBOARD_RATES_HZ

    def heartbeat_fields(self, ap: Autopilot) -> tuple[int, int, int]:
        base = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (
            M.MAV_MODE_FLAG_SAFETY_ARMED if ap.armed else 0
        )
        if ap.failsafe_reason is not None:
            status = M.MAV_STATE_CRITICAL
        else:
            status = M.MAV_STATE_ACTIVE if ap.armed else M.MAV_STATE_STANDBY
        return base, self._shown(ap), status

    def _shown(self, ap: Autopilot) -> int:
        if ap.precision and ap.mode is FlightMode.LAND:
            return custom_mode(MAIN_AUTO, SUB_PRECLAND)
        return self._hold_mode if ap.mode is FlightMode.HOLD else MODE_OF[ap.mode]

    def autopilot_version(self, sysid: int) -> Message:
        return messages.autopilot_version(CAPABILITIES, PX4_VERSION, sysid)

    # ------------------------------------------------------------ modes
    def _switch(self, p: PersonaContext, t_s: float, main: int, sub: int) -> int:
        """Switch to PX4 mode (main, sub); the MAV_RESULT."""
        ap = p.ap
        wanted = custom_mode(main, sub if main == MAIN_AUTO else 0)
        if wanted == self._shown(ap):
            return CommandResult.ACCEPTED
        if main == MAIN_OFFBOARD:
            return ap.set_mode(t_s, FlightMode.OFFBOARD)
        if main == MAIN_AUTO and sub == SUB_LOITER:
            self._hold_mode = wanted
            return ap.set_mode(t_s, FlightMode.HOLD)
        if main == MAIN_AUTO and sub == SUB_LAND:
            return ap.land(t_s)
        if main == MAIN_AUTO and sub == SUB_PRECLAND:
            return ap.precision_land(t_s)
        if main == MAIN_AUTO and sub == SUB_TAKEOFF:
            return ap.takeoff(t_s, p.params.value("MIS_TAKEOFF_ALT"))
        name = _MAIN_NAMES.get(main, str(main))
        if main == MAIN_AUTO:
            name = f"{name} {_SUB_NAMES.get(sub, str(sub))}"
        why = "no RC" if main in (1, 2, 3, 5, 7, 8) else "not simulated by simbridge"
        p.say(t_s, Severity.CRITICAL, f"Switching to {name} is currently not possible: {why}")
        return CommandResult.TEMPORARILY_REJECTED

    def set_mode_command(self, p: PersonaContext, t_s: float, c: CommandArgs) -> int:
        if not round(c.p(1)) & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            p.say(t_s, Severity.WARNING, "DO_SET_MODE without CUSTOM_MODE_ENABLED unsupported")
            return CommandResult.TEMPORARILY_REJECTED
        return self._switch(p, t_s, round(c.p(2)), round(c.p(3)))

    def set_mode_message(self, p: PersonaContext, t_s: float, msg: Message, reply: Reply) -> None:
        if msg.target_system not in (0, p.sysid):
            return
        cm = int(msg.custom_mode)
        code = self._switch(p, t_s, (cm >> 16) & 0xFF, (cm >> 24) & 0xFF)
        # PX4 turns SET_MODE into a DO_SET_MODE command and acknowledges that command.
        reply(M.MAVLink_command_ack_message(M.MAV_CMD_DO_SET_MODE, code, 0, 0,
                                            msg.get_srcSystem(), msg.get_srcComponent()))

    def pilot_modes(self) -> tuple[str, ...]:
        return tuple(_PILOT_MODES)

    def pilot_switch(self, p: PersonaContext, t_s: float, name: str) -> int:
        main, sub = _PILOT_MODES[name]
        if main == MAIN_POSCTL:  # no RC sticks to fly with: Position mode holds still
            p.say(t_s, Severity.INFO, "Position mode (pilot's switch)")
            result = p.ap.set_mode(t_s, FlightMode.HOLD)
            self._hold_mode = custom_mode(MAIN_POSCTL)
            return result
        return self._switch(p, t_s, main, sub)

    def asks_to_land(self, c: CommandArgs) -> bool:
        return round(c.p(2)) == MAIN_AUTO and round(c.p(3)) in (SUB_LAND, SUB_PRECLAND)

    # ------------------------------------------------------------ arming, take-off, targets
    def arm_refusal(self, p: PersonaContext, t_s: float) -> int | None:
        return None

    def arm_result(self, r: CommandResult) -> int:
        return r

    def takeoff_command(self, p: PersonaContext, t_s: float, c: CommandArgs) -> int:
        minimum = p.params.value("MIS_TAKEOFF_ALT")
        alt_amsl = c.p(7)
        if c.frame is not None and c.frame not in (M.MAV_FRAME_GLOBAL, M.MAV_FRAME_GLOBAL_INT):
            alt_rel = alt_amsl  # COMMAND_INT in a relative frame
        else:
            alt_rel = alt_amsl - p.home.alt_amsl_m
        if not math.isfinite(alt_amsl):
            alt = minimum
        elif alt_rel < minimum:
            if alt_rel < minimum - 0.1:
                p.say(t_s, Severity.INFO, f"Using minimum takeoff altitude: {minimum:.2f} m")
            alt = minimum
        else:
            alt = alt_rel
        return p.ap.takeoff(t_s, alt)

    def accepts_targets(self, ap: Autopilot) -> bool:
        return True

    def land(self, p: PersonaContext, t_s: float) -> int:
        return p.ap.land(t_s)  # NAV_LAND is AUTO.LAND: PX4's commander ignores p2 here

    def landing_target(self, p: PersonaContext, t_s: float, msg: Message) -> None:
        """PX4 takes position_valid targets in LOCAL_NED only (docs/mavlink.md)."""
        if not msg.position_valid:
            return  # angles alone feed PX4's IR-LOCK estimator, which simbridge does not run
        if msg.frame != M.MAV_FRAME_LOCAL_NED:
            p.say(t_s, Severity.CRITICAL, f"landing target: coordinate frame {msg.frame} "
                  "unsupported")
            return
        xyz = (float(msg.x), float(msg.y), float(msg.z))
        if all(map(math.isfinite, xyz)):
            self._precland.targets.observe(t_s, xyz)

    def after_bad_target(self, p: PersonaContext, t_s: float) -> None:
        return None
