"""simbridge's PX4 persona in its own process, over real UDP, as pymavlink clients see it: the
offboard rules, the failsafe, the camera stream, a clean Ctrl-C."""

from __future__ import annotations

import signal
import socket
import subprocess
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
import pytest
from pymavlink import mavutil

from tests.support.ports import free_port
from tests.support.processes import Serve

pytestmark = pytest.mark.realtime

OFFBOARD, AUTO_LOITER = 393216, 50593792


@dataclass
class Vehicle:
    proc: subprocess.Popen[bytes]
    port: int
    video_port: int


@pytest.fixture
def spawn(serve: Serve) -> Callable[..., Vehicle]:
    """Start simbridge (PX4 persona, link to a free port)."""

    def start(*extra: str) -> Vehicle:
        port, video_port = free_port(socket.SOCK_DGRAM), free_port()
        proc = serve.start("--mavlink", f"udpout:127.0.0.1:{port}", "--no-gcs",
                           "--video-port", str(video_port), "--controller", "px4", *extra)
        return Vehicle(proc, port, video_port)

    return start


class Client:
    """A pymavlink ground station on the vehicle's offboard-API port."""

    def __init__(self, port: int) -> None:
        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255,
                                               source_component=190)
        self.texts: list[str] = []
        self.heartbeat: Any = None
        assert self.wait(lambda m: m.get_type() == "HEARTBEAT", 10.0), "no heartbeat"

    def wait(self, pred: Callable[[Any], bool], timeout_s: float) -> Any:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            m = self.conn.recv_match(blocking=True, timeout=0.1)
            if m is None:
                continue
            if m.get_type() == "STATUSTEXT":
                self.texts.append(m.text)
            if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1:
                self.heartbeat = m
            if pred(m):
                return m
        return None

    def command(self, cmd: int, *params: float, compid: int = 1) -> int:
        p = (list(params) + [0.0] * 7)[:7]
        self.conn.mav.command_long_send(1, compid, cmd, 0, *p)
        ack = self.wait(lambda m: m.get_type() == "COMMAND_ACK" and m.command == cmd, 2.0)
        assert ack is not None, f"command {cmd} not acknowledged"
        return int(ack.result)

    def setpoint(self, n: float, e: float, d: float, frame: int = 1) -> None:
        self.conn.mav.set_position_target_local_ned_send(0, 1, 1, frame, 0x09F8, n, e, d,
                                                         0, 0, 0, 0, 0, 0, 0.0, 0.0)

    def stream(self, seconds: float, n: float, e: float, d: float, frame: int = 1) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.setpoint(n, e, d, frame)
            self.wait(lambda m: False, 0.05)  # 20 Hz, reading meanwhile

    def mode(self) -> int:
        self.wait(lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1, 1.5)
        return int(self.heartbeat.custom_mode)

    def text_containing(self, part: str, timeout_s: float) -> bool:
        """Whether a STATUSTEXT (chunks of one text joined) containing ``part`` arrives."""
        def seen() -> bool:
            return part in "".join(self.texts)
        return seen() or self.wait(lambda m: seen(), timeout_s) is not None


def test_offboard_refused_without_stream_and_accepted_with_one(
    spawn: Callable[..., Vehicle],
) -> None:
    c = Client(spawn("--no-video").port)
    assert c.command(176, 1, 6) == mavutil.mavlink.MAV_RESULT_TEMPORARILY_REJECTED
    assert c.text_containing("Offboard refused", 1.0)
    c.stream(1.2, 0.0, 0.0, -0.5)
    assert c.command(176, 1, 6) == mavutil.mavlink.MAV_RESULT_ACCEPTED
    assert c.mode() == OFFBOARD


def test_wrong_frame_is_reported_by_statustext(spawn: Callable[..., Vehicle]) -> None:
    c = Client(spawn("--no-video").port)
    c.setpoint(0.0, 0.0, -1.0, frame=0)  # the frame field left 0: a classic
    assert c.text_containing("coordinate frame 0 unsupported", 1.0), c.texts


def test_setpoint_loss_triggers_the_failsafe(spawn: Callable[..., Vehicle]) -> None:
    c = Client(spawn("--no-video").port)
    assert c.command(400, 1) == 0
    c.stream(1.2, 0.0, 0.0, -0.5)
    assert c.command(176, 1, 6) == 0
    c.stream(1.0, 0.0, 0.0, -0.5)  # offboard take-off to 0.5 m
    t_stop = time.monotonic()
    assert c.text_containing("Failsafe", 2.0), c.texts
    assert 0.7 < time.monotonic() - t_stop < 2.0  # COM_OF_LOSS_T = 1 s, not at once
    assert c.mode() == AUTO_LOITER
    assert c.heartbeat.system_status == mavutil.mavlink.MAV_STATE_CRITICAL


def test_camera_stream_is_discovered_opened_and_shows_the_line(
    spawn: Callable[..., Vehicle],
) -> None:
    v = spawn("--takeoff-alt", "1.1")
    c = Client(v.port)
    assert c.wait(lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 100, 2.0)
    c.conn.mav.command_long_send(1, 100, 512, 0, 269, 0, 0, 0, 0, 0, 0)
    info = c.wait(lambda m: m.get_type() == "VIDEO_STREAM_INFORMATION", 2.0)
    assert info is not None and info.uri == f"http://127.0.0.1:{v.video_port}/stream.mjpg"
    assert c.command(400, 1) == 0
    assert c.command(22, *[float("nan")] * 7) == 0
    assert c.wait(lambda m: m.get_type() == "LOCAL_POSITION_NED" and m.z < -1.05, 6.0)
    cap = cv2.VideoCapture(info.uri, cv2.CAP_FFMPEG)
    try:
        assert cap.isOpened(), info.uri
        for _ in range(3):  # frames rendered after the climb
            ok, bgr = cap.read()
            assert ok
    finally:
        cap.release()
    assert bgr.shape == (120, 160, 3)
    red = (bgr[:, :, 2] > 150) & (bgr[:, :, 1] < 80)
    assert red.sum() > 50, "the red line under the start point is not in the frame"
    assert np.median(bgr[:, :, 1]) > 100  # and the rest is the grey floor


def test_sigint_stops_cleanly_and_garbage_never_crashes_it(spawn: Callable[..., Vehicle]) -> None:
    v = spawn("--no-video")
    c = Client(v.port)
    for junk in (b"\xfd\xff\x00junk", b"\xfe\x09" + bytes(20), bytes(range(256))):
        c.conn.write(junk)
    assert c.command(31000) == mavutil.mavlink.MAV_RESULT_UNSUPPORTED  # still serving
    v.proc.send_signal(signal.SIGINT)
    assert v.proc.wait(3) == 0
