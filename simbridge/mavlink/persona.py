"""The vehicle's MAVLink face: :class:`Persona` translates MAVLink to and from
:class:`simbridge.autopilot.autopilot.Autopilot` for one flight stack. It serves command
plumbing, the message-protocol microservices (intervals, REQUEST_MESSAGE, parameters, TIMESYNC,
home), position targets and STATUSTEXT; its :class:`~simbridge.mavlink.stack.FlightStack`
(:mod:`.px4`, :mod:`.ardupilot`) supplies what differs: heartbeat mode encoding, mode
switching, take-off semantics, parameter names, default stream rates, AUTOPILOT_VERSION. No
I/O here: a handler gets a ``reply`` callable (it sends from the autopilot component on the
link the request came in on) and broadcasts are queued for
:class:`simbridge.mavlink.server.MavlinkServer`.

Rules kept from the real stacks (docs/mavlink.md): every COMMAND_LONG / COMMAND_INT addressed
to us is acknowledged to its sender, unknown ones with UNSUPPORTED; messages for another system
or component are ignored; packets from our own system id (MAVSDK as a companion uses sysid 1)
are served like any other. Faults on purpose (:attr:`Persona.faults`, from ``simbridge serve
--autopilot-fault``) refuse or drop commands, withhold telemetry and silence the vehicle
(:mod:`simbridge.mavlink.fault_injection`).
"""

from __future__ import annotations

import logging
from collections.abc import Callable

from pymavlink.dialects.v20 import all as mavlink2

from simbridge.autopilot.autopilot import Autopilot
from simbridge.autopilot.modes import CommandResult, FlightMode, Severity
from simbridge.autopilot.telemetry import VehicleTelemetry
from simbridge.mavlink import messages
from simbridge.mavlink.estimator_boot import EstimatorBoot
from simbridge.mavlink.fault_injection import IGNORE, FaultInjection
from simbridge.mavlink.geo import Home
from simbridge.mavlink.messages import Message, Reply
from simbridge.mavlink.position_target import BadTarget, read_target
from simbridge.mavlink.stack import CommandArgs, FlightStack
from simbridge.mavlink.statustext import StatusTextQueue
from simbridge.mavlink.streams import StreamSchedule

M = mavlink2
log = logging.getLogger(__name__)

AUTOPILOT_COMPID = M.MAV_COMP_ID_AUTOPILOT1

# What the persona can produce on request or as a stream (HEARTBEAT is sent by the server).
STREAMABLE = frozenset({
    M.MAVLINK_MSG_ID_SYS_STATUS, M.MAVLINK_MSG_ID_SYSTEM_TIME, M.MAVLINK_MSG_ID_GPS_RAW_INT,
    M.MAVLINK_MSG_ID_ATTITUDE, M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION,
    M.MAVLINK_MSG_ID_LOCAL_POSITION_NED, M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
    M.MAVLINK_MSG_ID_VFR_HUD, M.MAVLINK_MSG_ID_TIMESYNC,
    M.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED, M.MAVLINK_MSG_ID_BATTERY_STATUS,
    M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, M.MAVLINK_MSG_ID_HOME_POSITION,
    M.MAVLINK_MSG_ID_EKF_STATUS_REPORT, M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN,
})  # fmt: skip

Handler = Callable[[float, CommandArgs], tuple[int, list[Message]]]


class Persona:
    """MAVLink <-> Autopilot for one flight stack (see the module docstring)."""

    def __init__(
        self, stack: FlightStack, autopilot: Autopilot, home: Home | None = None, sysid: int = 1,
        unix_time_at_start_s: float = 0.0,
    ) -> None:  # fmt: skip
        self.stack = stack
        self.ap = autopilot
        self.home = home if home is not None else Home()
        self.sysid = sysid
        self.unix_time_at_start_s = unix_time_at_start_s
        autopilot.precland = stack.make_precland(autopilot)
        self.params = stack.make_params(autopilot, sysid)
        self._status = StatusTextQueue()
        self._commands: dict[int, Handler] = {
            M.MAV_CMD_COMPONENT_ARM_DISARM: self._cmd_arm,
            M.MAV_CMD_NAV_TAKEOFF: self._cmd_takeoff,
            M.MAV_CMD_NAV_LAND: self._cmd_land,
            M.MAV_CMD_DO_SET_MODE: self._cmd_set_mode,
            M.MAV_CMD_REQUEST_MESSAGE: self._cmd_request_message,
            M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: self._cmd_request_version,
            M.MAV_CMD_GET_HOME_POSITION: self._cmd_get_home,
            M.MAV_CMD_SET_MESSAGE_INTERVAL: self._cmd_interval,
            M.MAV_CMD_GET_MESSAGE_INTERVAL: self._cmd_interval,
        }
        self._schedules: dict[str, StreamSchedule] = {}
        self.bad_commands = 0  # commands answered FAILED for parameters no handler could use
        self.faults = FaultInjection(())  # faults on purpose (simbridge serve --autopilot-fault)
        self.boot = EstimatorBoot()  # a slow estimator at boot (simbridge serve --ready-delay)

    @property
    def name(self) -> str:
        """The flight stack's name ("px4", "ardupilot")."""
        return self.stack.name

    # ------------------------------------------------------------ what the server calls
    def heartbeat_fields(self) -> tuple[int, int, int]:
        """(base_mode, custom_mode, system_status) for the HEARTBEAT."""
        return self.stack.heartbeat_fields(self.ap)

    def heartbeat(self) -> mavlink2.MAVLink_heartbeat_message:
        base, custom, status = self.heartbeat_fields()
        return M.MAVLink_heartbeat_message(
            M.MAV_TYPE_QUADROTOR, self.stack.mav_autopilot, base, custom, status, 3
        )

    def schedule_for(self, link_name: str, profile: str) -> StreamSchedule:
        """The stream schedule of one link (created with the persona's defaults)."""
        sched = self._schedules.get(link_name)
        if sched is None:
            sched = StreamSchedule(self.stack.default_rates_hz(profile),
                                   STREAMABLE | {self.stack.truth_message_id})
            self._schedules[link_name] = sched
        return sched

    def step_faults(self, t_s: float) -> None:
        """Start the faults due at ``t_s``; after a reboot the links start afresh, with the
        stack's default stream rates."""
        self.faults.step(self, self.stack, t_s)
        if self.faults.rebooted:
            self.faults.rebooted = False
            self._schedules.clear()

    def silent(self, t_s: float) -> bool:
        """Rebooting: nothing is sent or heard."""
        return self.faults.silent(t_s)

    def pop_broadcasts(self, t_s: float) -> list[Message]:
        """STATUSTEXT from the autopilot's events and the persona's own notes, oldest first."""
        for ev in self.ap.pop_events():
            self.say(t_s, ev.severity, ev.text, repeat=True)
        for text in self.boot.due_texts(t_s):
            self.say(t_s, Severity.INFO, text)
        return self._status.pop()

    def say(self, t_s: float, severity: Severity | int, text: str, repeat: bool = False) -> None:
        """Queue a STATUSTEXT (the same text at most once a second unless ``repeat``)."""
        self._status.say(t_s, severity, text, repeat)

    def stream_message(self, msg_id: int, t_s: float, tel: VehicleTelemetry) -> Message | None:
        """One telemetry message by id, from the snapshot ``tel``; None if there is nothing."""
        if self.faults.withholds(msg_id, t_s) or self.boot.withholds(msg_id, t_s):
            return None
        if msg_id == M.MAVLINK_MSG_ID_ATTITUDE:
            return messages.attitude(tel)
        if msg_id == self.stack.truth_message_id:  # the simulator's truth, not the estimate
            truth = self.ap.ground_truth()
            if msg_id == M.MAVLINK_MSG_ID_SIM_STATE:
                return messages.sim_state(truth, self.home)
            return messages.hil_state_quaternion(truth, self.home)
        if msg_id == M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION:
            return messages.attitude_quaternion(tel)
        if msg_id == M.MAVLINK_MSG_ID_LOCAL_POSITION_NED:
            return messages.local_position_ned(tel)
        if msg_id == M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
            return messages.global_position_int(tel, self.home)
        if msg_id == M.MAVLINK_MSG_ID_GPS_RAW_INT:
            return messages.gps_raw_int(tel, self.home)
        if msg_id == M.MAVLINK_MSG_ID_VFR_HUD:
            return messages.vfr_hud(tel, self.home)
        if msg_id == M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE:
            return messages.extended_sys_state(tel)
        if msg_id == M.MAVLINK_MSG_ID_SYS_STATUS:
            return messages.sys_status(tel.failsafe_reason is None, self.faults.battery_low(t_s))
        if msg_id == M.MAVLINK_MSG_ID_BATTERY_STATUS:
            return messages.battery_status(self.faults.battery_low(t_s))
        if msg_id == M.MAVLINK_MSG_ID_SYSTEM_TIME:
            return messages.system_time(t_s, self.unix_time_at_start_s + t_s)
        if msg_id == M.MAVLINK_MSG_ID_HOME_POSITION:
            return messages.home_position(self.home, t_s)
        if msg_id == M.MAVLINK_MSG_ID_EKF_STATUS_REPORT:
            return messages.ekf_status_report(self.boot.ekf_flags(t_s))
        if msg_id == M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN:
            return messages.gps_global_origin(self.home, t_s) if self.boot.origin_set(t_s) else None
        if msg_id == M.MAVLINK_MSG_ID_TIMESYNC:
            return M.MAVLink_timesync_message(0, int(t_s * 1e9))  # our request; clients answer
        if msg_id == M.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED:
            if tel.target_position_ned_m is None:
                return None
            return messages.position_target_local_ned(
                t_s, tel.target_position_ned_m, tel.target_yaw_rad,
                self.ap.target_velocity_ned_m_s,
            )
        return None

    def handle(self, t_s: float, msg: Message, reply: Reply, link_name: str) -> None:
        """Serve one received message (already routed to the autopilot component)."""
        kind = msg.get_type()
        self.boot.heard(t_s)
        if kind in ("COMMAND_LONG", "COMMAND_INT"):
            self._on_command(t_s, msg, reply, link_name)
        elif kind == "SET_POSITION_TARGET_LOCAL_NED":
            self._on_set_position_target(t_s, msg)
        elif kind == "LANDING_TARGET":
            landing = self.ap.precision and self.ap.mode is FlightMode.LAND
            if self.faults.keeps_landing_target(landing):
                self.stack.landing_target(self, t_s, msg)
        elif kind == "SET_MODE":
            self.stack.set_mode_message(self, t_s, msg, reply)
        elif kind == "PARAM_REQUEST_READ":
            p = self.params.find(_text(msg.param_id), int(msg.param_index))
            if p is None:
                log.info("parameter %r (index %d) unknown: not answered, as the real stack "
                         "does", _text(msg.param_id), msg.param_index)
            else:
                reply(self.params.message(p))
        elif kind == "PARAM_REQUEST_LIST":
            for p in self.params:
                reply(self.params.message(p))
        elif kind == "PARAM_SET":
            self._on_param_set(t_s, msg, reply)
        elif kind == "TIMESYNC":
            if msg.tc1 == 0:  # a request: answer with our time, echo theirs
                reply(M.MAVLink_timesync_message(int(t_s * 1e9), msg.ts1))
        elif kind == "REQUEST_DATA_STREAM":
            sched = self._schedules.get(link_name)
            if sched is not None:
                sched.set_group(msg.req_stream_id, float(msg.req_message_rate),
                                bool(msg.start_stop), t_s)
        elif kind == "MISSION_REQUEST_LIST":  # QGC asks on connect: we carry no mission
            reply(M.MAVLink_mission_count_message(
                msg.get_srcSystem(), msg.get_srcComponent(), 0, msg.mission_type))
        elif kind in ("SET_POSITION_TARGET_GLOBAL_INT", "SET_ATTITUDE_TARGET"):
            self.say(t_s, Severity.WARNING,
                     f"simbridge ignores {kind}: send SET_POSITION_TARGET_LOCAL_NED")
        elif kind == "PING" and msg.target_system == 0:
            reply(M.MAVLink_ping_message(msg.time_usec, msg.seq, msg.get_srcSystem(),
                                         msg.get_srcComponent()))

    # ------------------------------------------------------------ commands
    def _on_command(self, t_s: float, msg: Message, reply: Reply, link_name: str) -> None:
        is_int = msg.get_type() == "COMMAND_INT"
        raw = (msg.param1, msg.param2, msg.param3, msg.param4,
               msg.x if is_int else msg.param5, msg.y if is_int else msg.param6,
               msg.z if is_int else msg.param7)
        p1, p2, p3, p4, p5, p6, p7 = (float(v) for v in raw)
        args = CommandArgs(int(msg.command), (p1, p2, p3, p4, p5, p6, p7),
                           int(msg.frame) if is_int else None,
                           msg.get_srcSystem(), msg.get_srcComponent(), link_name)
        handler = self._commands.get(args.command)
        follow: list[Message] = []
        code: int
        faulty = self.faults.commands.answer(self.stack, args)
        if faulty == IGNORE:
            log.info("command %d ignored (--ignore-command)", args.command)
            return
        if faulty is not None:
            code = faulty
            self.say(t_s, Severity.WARNING, f"Command {args.command} denied (--refuse-command)")
        elif handler is None:
            code = CommandResult.UNSUPPORTED
            log.info("command %d from %d/%d unsupported", args.command, args.src_system,
                     args.src_component)
        else:
            try:
                code, follow = handler(t_s, args)
            except (ValueError, OverflowError) as exc:  # a parameter no handler can use
                self.bad_commands += 1
                log.warning("command %d from %d/%d failed: bad parameters %s (%s)", args.command,
                            args.src_system, args.src_component, args.params, exc)
                code = CommandResult.FAILED
            except Exception:  # a handler bug must never kill the vehicle: answer FAILED
                log.exception("command %d failed", args.command)
                code = CommandResult.FAILED
        reply(M.MAVLink_command_ack_message(args.command, code, 0, 0, args.src_system,
                                            args.src_component))
        for m in follow:
            reply(m)

    def _cmd_arm(self, t_s: float, c: CommandArgs) -> tuple[int, list[Message]]:
        stack = self.stack
        if c.p(1) == 1.0:
            refused = stack.arm_refusal(self, t_s)
            if refused is not None:
                return refused, []
            return stack.arm_result(self.ap.arm(t_s)), []
        if c.p(1) == 0.0:
            force = round(c.p(2)) == stack.force_disarm_magic
            return stack.arm_result(self.ap.disarm(t_s, force=force)), []
        return CommandResult.DENIED, []

    def _cmd_takeoff(self, t_s: float, c: CommandArgs) -> tuple[int, list[Message]]:
        return self.stack.takeoff_command(self, t_s, c), []

    def _cmd_set_mode(self, t_s: float, c: CommandArgs) -> tuple[int, list[Message]]:
        return self.stack.set_mode_command(self, t_s, c), []

    def _cmd_land(self, t_s: float, c: CommandArgs) -> tuple[int, list[Message]]:
        return self.stack.land(self, t_s), []

    def _cmd_request_message(self, t_s: float, c: CommandArgs) -> tuple[int, list[Message]]:
        msg_id = c.message_id(1)
        if msg_id == M.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            return CommandResult.ACCEPTED, [self.stack.autopilot_version(self.sysid)]
        if msg_id in STREAMABLE:
            m = self.stream_message(msg_id, t_s, self.ap.telemetry())
            if m is not None:
                return CommandResult.ACCEPTED, [m]
        return CommandResult.UNSUPPORTED, []

    def _cmd_request_version(self, t_s: float, c: CommandArgs) -> tuple[int, list[Message]]:
        return CommandResult.ACCEPTED, [self.stack.autopilot_version(self.sysid)]

    def _cmd_get_home(self, t_s: float, c: CommandArgs) -> tuple[int, list[Message]]:
        if self.boot.withholds(M.MAVLINK_MSG_ID_HOME_POSITION, t_s):
            return CommandResult.FAILED, []  # no home before a position
        return CommandResult.ACCEPTED, [messages.home_position(self.home, t_s)]

    def _cmd_interval(self, t_s: float, c: CommandArgs) -> tuple[int, list[Message]]:
        """SET_MESSAGE_INTERVAL (511) and GET_MESSAGE_INTERVAL (510), for the asking link."""
        sched = self._schedules.get(c.link_name)
        msg_id = c.message_id(1)
        if sched is None:
            return CommandResult.FAILED, []
        if c.command == M.MAV_CMD_GET_MESSAGE_INTERVAL:
            if msg_id > 0xFFFF:  # MESSAGE_INTERVAL carries a 16-bit id
                return CommandResult.UNSUPPORTED, []
            return CommandResult.ACCEPTED, [
                M.MAVLink_message_interval_message(msg_id, sched.interval_us(msg_id))
            ]
        if not sched.set_interval_us(msg_id, c.p(2), t_s):
            return CommandResult.UNSUPPORTED, []
        return CommandResult.ACCEPTED, []

    # ------------------------------------------------------------ parameters
    def _on_param_set(self, t_s: float, msg: Message, reply: Reply) -> None:
        name = _text(msg.param_id)
        p = self.params.get(name)
        if p is None:
            log.info("PARAM_SET %r: unknown parameter, ignored", name)
            return
        before = p.value
        self.params.set(name, float(msg.param_value), int(msg.param_type))
        if not p.writable:
            self.say(t_s, Severity.WARNING,
                     f"{name} is fixed in simbridge ({before:g}); set it on the command line")
        reply(self.params.message(p))

    # ------------------------------------------------------------ position targets
    def _on_set_position_target(self, t_s: float, msg: Message) -> None:
        frame = int(msg.coordinate_frame)
        if frame not in self.stack.set_position_frames:
            self._bad_target(t_s, f"SET_POSITION_TARGET_LOCAL_NED coordinate frame {frame} "
                                  "unsupported")
            return
        try:
            target = read_target(msg, self.stack.velocity_per_axis, self.ap.telemetry)
        except BadTarget as exc:
            self._bad_target(t_s, str(exc))
            return
        if self.stack.accepts_targets(self.ap):
            n, e, d = target.position_ned_m
            self.ap.set_position_target(t_s, n, e, d, target.yaw_rad, target.velocity_ned_m_s)

    def _bad_target(self, t_s: float, text: str) -> None:
        log.warning("%s", text)
        self.say(t_s, Severity.WARNING, text)
        self.stack.after_bad_target(self, t_s)


def _text(v: object) -> str:
    if isinstance(v, bytes):
        v = v.decode("ascii", errors="replace")
    return str(v).split("\x00", 1)[0]
