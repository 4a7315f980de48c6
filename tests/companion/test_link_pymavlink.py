"""The pymavlink driver against a tiny fake vehicle on a real UDP socket (127.0.0.1).

The fake speaks just enough MAVLink 2 to pin what the driver puts on the wire and how it reads
the answers; the end-to-end flights (tests/e2e) fly it against simbridge's full personas.
"""

from __future__ import annotations

import math
import socket
import threading
import time
from collections.abc import Iterator
from typing import Any

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav2

from companion.adapters.mavlink_names import mode_name
from companion.adapters.pymavlink_connection import PymavlinkParams
from companion.adapters.pymavlink_link import PymavlinkLink
from companion.adapters.vehicle_link import (
    AutopilotKind,
    CommandRefused,
    LinkLost,
    NoHeartbeat,
    OffboardRejected,
)
from companion.core.types import Setpoint

M = mav2
FAST = PymavlinkParams(ack_timeout_s=0.05, heartbeat_timeout_s=0.5, mode_confirm_s=0.5)


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class FakeVehicle:
    """Sends to the driver's udpin port like PX4 SITL's offboard link; answers commands.

    ``acks`` maps a command to the MAV_RESULT to answer (None: never answer); unlisted commands
    are ACCEPTED. ``texts`` maps a command to a STATUSTEXT sent with its ACK.
    """

    def __init__(self, port: int, autopilot: int = M.MAV_AUTOPILOT_PX4) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.02)
        self.dest = ("127.0.0.1", port)
        self.mav = M.MAVLink(self, srcSystem=1, srcComponent=1)
        self.cam = M.MAVLink(self, srcSystem=1, srcComponent=100)
        self.parser = M.MAVLink(None)
        self.autopilot = autopilot
        self.custom_mode = 50593792  # AUTO.LOITER
        self.base_mode = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        self.acks: dict[int, int | None] = {}
        self.texts: dict[int, str] = {}
        self.received: list[Any] = []
        self.heartbeat = True
        self.stream_uri: str | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)

    def write(self, buf: bytes) -> None:
        self.sock.sendto(buf, self.dest)

    def start(self) -> FakeVehicle:
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join()
        self.sock.close()

    def _loop(self) -> None:
        next_s = 0.0
        while not self._stop.is_set():
            now = time.monotonic()
            if now >= next_s:
                next_s = now + 0.05
                self.cam.send(self.cam.heartbeat_encode(M.MAV_TYPE_CAMERA,
                                                        M.MAV_AUTOPILOT_INVALID, 0, 0, 4))
                if self.heartbeat:
                    self.mav.send(self.mav.heartbeat_encode(
                        M.MAV_TYPE_QUADROTOR, self.autopilot, self.base_mode,
                        self.custom_mode, M.MAV_STATE_STANDBY))
                self.mav.send(self.mav.local_position_ned_encode(0, 1.0, 2.0, -0.5, 0, 0, 0))
                self.mav.send(self.mav.attitude_encode(0, 0, 0, 0.25, 0, 0, 0))
                self.mav.send(self.mav.home_position_encode(0, 0, 0, 0, 0, 0, [1, 0, 0, 0],
                                                            0, 0, 0))
            try:
                data = self.sock.recv(65536)
            except TimeoutError:
                continue
            for msg in self.parser.parse_buffer(data) or []:
                self.received.append(msg)
                if msg.get_type() == "COMMAND_LONG":
                    self._on_command(msg)

    def _on_command(self, msg: Any) -> None:
        cmd = msg.command
        if cmd == M.MAV_CMD_REQUEST_MESSAGE and msg.target_component == 100:
            if self.stream_uri and int(msg.param1) == M.MAVLINK_MSG_ID_VIDEO_STREAM_INFORMATION:
                self.cam.send(self.cam.video_stream_information_encode(
                    1, 1, 2, 1, 5.0, 160, 120, 0, 0, 58, b"down", self.stream_uri.encode()))
            return
        result = self.acks.get(cmd, M.MAV_RESULT_ACCEPTED)
        if result is None:
            return
        text = self.texts.get(cmd)
        if text:  # long texts travel in 50-character chunks with a shared id
            chunks = [text[i:i + 50] for i in range(0, len(text), 50)]
            for seq, chunk in enumerate(chunks):
                self.mav.send(self.mav.statustext_encode(4, chunk.encode(), 7 if len(chunks) > 1
                                                         else 0, seq))
        self.mav.send(self.mav.command_ack_encode(cmd, result, 0, 0, msg.get_srcSystem(),
                                                  msg.get_srcComponent()))
        if result == M.MAV_RESULT_ACCEPTED:
            if cmd == M.MAV_CMD_COMPONENT_ARM_DISARM:
                self.base_mode |= M.MAV_MODE_FLAG_SAFETY_ARMED if msg.param1 else 0
            elif cmd == M.MAV_CMD_DO_SET_MODE:
                self.custom_mode = (int(msg.param2) << 16) | (int(msg.param3) << 24)

    def of_type(self, kind: str) -> list[Any]:
        return [m for m in list(self.received) if m.get_type() == kind]


@pytest.fixture
def px4() -> Iterator[tuple[FakeVehicle, PymavlinkLink]]:
    port = _free_udp_port()
    link = PymavlinkLink(f"udpin:127.0.0.1:{port}", FAST)
    vehicle = FakeVehicle(port).start()
    try:
        yield vehicle, link
    finally:
        link.close()
        vehicle.stop()


def test_connect_finds_the_autopilot_not_the_camera(px4: tuple[FakeVehicle, PymavlinkLink]
                                                    ) -> None:
    _, link = px4
    info = link.connect(2.0)
    assert (info.autopilot, info.sysid, info.compid) == (AutopilotKind.PX4, 1, 1)
    assert link.flight_mode == "AUTO.LOITER"
    link.wait_ready(2.0)
    sample = link.telemetry()
    assert sample is not None
    assert sample.telemetry.position_ned_m == (1.0, 2.0, -0.5)
    assert sample.telemetry.yaw_rad == pytest.approx(0.25)


def test_ardupilot_is_told_apart_by_its_heartbeat() -> None:
    port = _free_udp_port()
    link = PymavlinkLink(f"udpin:127.0.0.1:{port}", FAST)
    vehicle = FakeVehicle(port, M.MAV_AUTOPILOT_ARDUPILOTMEGA)
    vehicle.custom_mode = 4
    vehicle.start()
    try:
        assert link.connect(2.0).autopilot is AutopilotKind.ARDUPILOT
        assert link.flight_mode == "GUIDED" and link.in_offboard()
    finally:
        link.close()
        vehicle.stop()


def test_no_heartbeat_names_the_connection_and_what_to_check() -> None:
    conn = f"udpin:127.0.0.1:{_free_udp_port()}"
    with pytest.raises(NoHeartbeat) as err:
        PymavlinkLink(conn, FAST).connect(0.3)
    assert conn in str(err.value) and "14540" in str(err.value)


def test_setpoints_go_out_as_local_ned_position_and_yaw(px4: tuple[FakeVehicle, PymavlinkLink]
                                                        ) -> None:
    vehicle, link = px4
    link.connect(2.0)
    link.send_setpoint(Setpoint(1.5, -0.5, -1.1, 0.3))
    deadline = time.monotonic() + 2.0
    while not vehicle.of_type("SET_POSITION_TARGET_LOCAL_NED") and time.monotonic() < deadline:
        time.sleep(0.01)
    sp = vehicle.of_type("SET_POSITION_TARGET_LOCAL_NED")[0]
    assert (sp.target_system, sp.target_component) == (1, 1)
    assert sp.coordinate_frame == M.MAV_FRAME_LOCAL_NED and sp.type_mask == 0x09F8
    assert (sp.x, sp.y, sp.z, sp.yaw) == pytest.approx((1.5, -0.5, -1.1, 0.3))
    assert sp.get_header().mlen > 0 and sp.get_msgbuf()[0] == 0xFD  # MAVLink 2 framing


def test_offboard_refusal_carries_the_autopilots_reassembled_statustext(
        px4: tuple[FakeVehicle, PymavlinkLink]) -> None:
    vehicle, link = px4
    text = "Offboard refused: stream position setpoints at > 2 Hz for 1 s before switching"
    vehicle.acks[M.MAV_CMD_DO_SET_MODE] = M.MAV_RESULT_TEMPORARILY_REJECTED
    vehicle.texts[M.MAV_CMD_DO_SET_MODE] = text
    link.connect(2.0)
    with pytest.raises(OffboardRejected) as err:
        link.start_offboard()
    assert err.value.result == "TEMPORARILY_REJECTED"
    assert err.value.statustext == text


def test_an_unanswered_command_is_resent_then_reported(px4: tuple[FakeVehicle, PymavlinkLink]
                                                       ) -> None:
    vehicle, link = px4
    vehicle.acks[M.MAV_CMD_COMPONENT_ARM_DISARM] = None
    link.connect(2.0)
    with pytest.raises(CommandRefused) as err:
        link.arm()
    assert "no COMMAND_ACK after 4 tries" in str(err.value)
    arms = [m for m in vehicle.of_type("COMMAND_LONG")
            if m.command == M.MAV_CMD_COMPONENT_ARM_DISARM]
    assert [m.confirmation for m in arms] == [0, 1, 2, 3]


def test_px4_arm_and_offboard_switch_modes_and_wait_for_the_heartbeat(
        px4: tuple[FakeVehicle, PymavlinkLink]) -> None:
    vehicle, link = px4
    link.connect(2.0)
    link.arm()
    assert link.armed
    link.start_offboard()
    assert link.in_offboard() and link.flight_mode == "OFFBOARD"
    mode = [m for m in vehicle.of_type("COMMAND_LONG") if m.command == M.MAV_CMD_DO_SET_MODE][-1]
    assert (mode.param1, mode.param2, mode.param3) == (1, 6, 0)
    link.takeoff(1.1)
    takeoff = [m for m in vehicle.of_type("COMMAND_LONG") if m.command == M.MAV_CMD_NAV_TAKEOFF]
    assert math.isnan(takeoff[0].param7)  # PX4 flies to MIS_TAKEOFF_ALT, which was set first
    assert vehicle.of_type("PARAM_SET")[0].param_id == "MIS_TAKEOFF_ALT"


def test_camera_discovery_returns_the_advertised_uri(px4: tuple[FakeVehicle, PymavlinkLink]
                                                     ) -> None:
    vehicle, link = px4
    vehicle.stream_uri = "http://127.0.0.1:8090/stream.mjpg"
    link.connect(2.0)
    assert link.video_stream_uris(2.0) == ["http://127.0.0.1:8090/stream.mjpg"]


def test_heartbeat_silence_is_link_lost(px4: tuple[FakeVehicle, PymavlinkLink]) -> None:
    vehicle, link = px4
    link.connect(2.0)
    link.ensure_alive()
    vehicle.heartbeat = False
    time.sleep(0.7)
    with pytest.raises(LinkLost, match="no heartbeat"):
        link.ensure_alive()


@pytest.mark.parametrize(("kind", "custom_mode", "name"), [
    (AutopilotKind.PX4, 393216, "OFFBOARD"),  # MAVLINK.md's numbers
    (AutopilotKind.PX4, 33816576, "AUTO.TAKEOFF"),
    (AutopilotKind.PX4, 50593792, "AUTO.LOITER"),
    (AutopilotKind.PX4, 100925440, "AUTO.LAND"),
    (AutopilotKind.PX4, 196608, "POSCTL"),
    (AutopilotKind.ARDUPILOT, 4, "GUIDED"),
    (AutopilotKind.ARDUPILOT, 9, "LAND"),
])
def test_mode_names(kind: AutopilotKind, custom_mode: int, name: str) -> None:
    assert mode_name(kind, custom_mode) == name
