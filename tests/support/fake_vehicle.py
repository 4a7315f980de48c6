"""A tiny fake vehicle on a real UDP socket (127.0.0.1) for the companion's vehicle links.

It speaks just enough MAVLink 2 to pin what a driver puts on the wire and how it reads the
answers; the end-to-end flights (tests/e2e) fly the drivers against simbridge's full personas.
"""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any, Protocol, TypeVar

from pymavlink.dialects.v20 import ardupilotmega as mav2

from tests.support.ports import free_port

M = mav2


class Closable(Protocol):
    def close(self) -> None: ...


LinkT = TypeVar("LinkT", bound=Closable)


class FakeVehicle:
    """Sends to the driver's udpin port like PX4 SITL's offboard link; answers commands.

    ``acks`` maps a command to the MAV_RESULT to answer (None: never answer); unlisted commands
    are ACCEPTED. ``texts`` maps a command to a STATUSTEXT sent with its ACK; a command in
    ``unacked`` is carried out but its ACK is lost. ``position`` (north,
    east, down, and their velocities) and ``yaw`` are what it reports; a test may make them NaN.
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
        self.unacked: set[int] = set()  # commands carried out whose ACK is lost
        self.received: list[Any] = []
        self.heartbeat = True
        self.silent = False  # sends nothing at all
        self.stream_uri: str | None = None
        self.position = (1.0, 2.0, -0.5, 0.0, 0.0, 0.0)
        self.yaw = 0.25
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
            if now >= next_s and not self.silent:
                next_s = now + 0.05
                self.cam.send(self.cam.heartbeat_encode(M.MAV_TYPE_CAMERA,
                                                        M.MAV_AUTOPILOT_INVALID, 0, 0, 4))
                if self.heartbeat:
                    self.mav.send(self.mav.heartbeat_encode(
                        M.MAV_TYPE_QUADROTOR, self.autopilot, self.base_mode,
                        self.custom_mode, M.MAV_STATE_STANDBY))
                self.mav.send(self.mav.local_position_ned_encode(0, *self.position))
                self.mav.send(self.mav.attitude_encode(0, 0, 0, self.yaw, 0, 0, 0))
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
        if cmd not in self.unacked:
            self.mav.send(self.mav.command_ack_encode(cmd, result, 0, 0, msg.get_srcSystem(),
                                                      msg.get_srcComponent()))
        if result == M.MAV_RESULT_ACCEPTED:
            if cmd == M.MAV_CMD_COMPONENT_ARM_DISARM:
                self.base_mode |= M.MAV_MODE_FLAG_SAFETY_ARMED if msg.param1 else 0
            elif cmd == M.MAV_CMD_DO_SET_MODE:
                self.custom_mode = (int(msg.param2) << 16) | (int(msg.param3) << 24)

    def of_type(self, kind: str) -> list[Any]:
        return [m for m in list(self.received) if m.get_type() == kind]

    def first(self, kind: str, timeout_s: float = 2.0) -> Any:
        """The first message of ``kind`` received, waiting up to ``timeout_s`` for it."""
        deadline = time.monotonic() + timeout_s
        while not self.of_type(kind) and time.monotonic() < deadline:
            time.sleep(0.01)
        got = self.of_type(kind)
        assert got, f"no {kind} within {timeout_s} s"
        return got[0]


@contextmanager
def vehicle_and_link(make_link: Callable[[str], LinkT], autopilot: int = M.MAV_AUTOPILOT_PX4,
                     custom_mode: int | None = None) -> Iterator[tuple[FakeVehicle, LinkT]]:
    """A fake vehicle sending to the ``udpin`` port of the link ``make_link(connection)``
    makes; both closed at the end. ``custom_mode``: the mode its heartbeat starts in."""
    port = free_port(socket.SOCK_DGRAM)
    link = make_link(f"udpin:127.0.0.1:{port}")
    vehicle = FakeVehicle(port, autopilot)
    if custom_mode is not None:
        vehicle.custom_mode = custom_mode
    vehicle.start()
    try:
        yield vehicle, link
    finally:
        link.close()
        vehicle.stop()
