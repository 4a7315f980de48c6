"""A simbridge vehicle (Autopilot, persona, server, camera component) on a loopback MAVLink
link, stepped on simulated time, for the persona tests."""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import all as mav

from simbridge.autopilot.autopilot import Autopilot
from simbridge.autopilot.rules import AutopilotRules
from simbridge.mavlink.ardupilot import ardupilot_persona
from simbridge.mavlink.camera_component import CameraComponent
from simbridge.mavlink.persona import Persona
from simbridge.mavlink.px4 import px4_persona
from simbridge.mavlink.server import MavlinkServer
from simbridge.sensors.camera import CameraParams
from tests.support.mavlink_loopback import LoopbackLink

CLIENT = (255, 190)  # a GCS-like client: sysid 255, compid 190
AUTO_LOITER, AUTO_TAKEOFF, OFFBOARD, AUTO_LAND = 50593792, 33816576, 393216, 100925440
URL = "http://127.0.0.1:8090/stream.mjpg"
GUIDED = 4  # ArduPilot Copter's custom mode


class Sim:
    """Autopilot + persona + server + camera component, stepped on simulated time."""

    def __init__(self, persona: str = "px4", **persona_kwargs: float) -> None:
        rules = AutopilotRules.px4() if persona == "px4" else AutopilotRules.ardupilot()
        self.ap = Autopilot(rules, "px4")
        self.persona: Persona = (
            px4_persona(self.ap)
            if persona == "px4"
            else ardupilot_persona(self.ap, **persona_kwargs)
        )
        self.link = LoopbackLink(peer=CLIENT)
        self.camera = CameraComponent(CameraParams(), URL)
        self.server = MavlinkServer(self.persona, [self.link], self.camera)
        self.k = 0

    @property
    def t(self) -> float:
        return self.k * self.ap.dt_s

    def run(self, seconds: float, each_step: object = None) -> None:
        for _ in range(round(seconds / self.ap.dt_s)):
            if callable(each_step):
                each_step()
            self.server.receive(self.t)
            self.k += 1
            self.ap.step(self.t)
            self.server.emit(self.t)

    def send(self, msg: mav.MAVLink_message, src: tuple[int, int] = CLIENT) -> None:
        self.link.inject(msg, src)
        self.server.receive(self.t)
        self.server.emit(self.t)

    def command(self, cmd: int, *params: float, compid: int = 1) -> int:
        """COMMAND_LONG to the vehicle; returns the ACK's result (asserting it came back)."""
        p = (list(params) + [0.0] * 7)[:7]
        self.link.sent = []
        self.send(mav.MAVLink_command_long_message(1, compid, cmd, 0, *p))
        acks = [m for m in self.link.sent if m.get_type() == "COMMAND_ACK"]
        assert len(acks) == 1 and acks[0].command == cmd, f"no single ACK for {cmd}: {acks}"
        ack = acks[0]
        assert (ack.target_system, ack.target_component) == CLIENT, "ACK not sent to the sender"
        assert ack.get_srcComponent() == compid, "ACK from the wrong component"
        return int(ack.result)

    def heartbeat(self) -> mav.MAVLink_message:
        self.link.sent = []
        self.run(1.0)
        beats = [m for m in self.link.sent if m.get_type() == "HEARTBEAT"
                 and m.get_srcComponent() == 1]
        return beats[-1]

    def texts(self) -> list[str]:
        """STATUSTEXT sent, long ones joined from their chunks (same id, by chunk_seq)."""
        out: list[str] = []
        chunks: dict[int, list[str]] = {}
        for m in self.link.sent:
            if m.get_type() != "STATUSTEXT":
                continue
            if m.id == 0:
                out.append(m.text)
            else:
                chunks.setdefault(m.id, []).append(m.text)
        return out + ["".join(parts) for parts in chunks.values()]

    def stream_setpoints(self, seconds: float, ned: tuple[float, float, float]) -> None:
        every = round(0.05 / self.ap.dt_s)  # 20 Hz, as MAVSDK streams
        count = [0]

        def sp() -> None:
            if count[0] % every == 0:
                self.link.inject(mav.MAVLink_set_position_target_local_ned_message(
                    0, 1, 1, mav.MAV_FRAME_LOCAL_NED, 0x09F8, *ned, 0, 0, 0, 0, 0, 0, 0.0, 0.0))
            count[0] += 1

        self.run(seconds, sp)

    def fly_offboard(self) -> None:
        """Arm (at t = 0), take off and fly offboard / guided at 1.1 m over the take-off point
        until t = 4 s."""
        if self.persona.name == "ardupilot":
            assert self.command(mav.MAV_CMD_DO_SET_MODE, 1, GUIDED) == 0
            assert self.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
            assert self.command(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 1.1) == 0
            self.run(2.5)
        else:
            assert self.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
            assert self.command(mav.MAV_CMD_NAV_TAKEOFF, *[math.nan] * 7) == 0
            self.run(2.5)
            self.stream_setpoints(1.2, (0.0, 0.0, -1.1))
            assert self.command(mav.MAV_CMD_DO_SET_MODE, 1, 6) == 0
        self.stream_setpoints(4.0 - self.t, (0.0, 0.0, -1.1))
