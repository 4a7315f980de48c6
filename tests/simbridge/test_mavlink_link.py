"""The transport layers: the MAVLink link's robustness, the MJPEG server (realtime: real
sockets), the real-time loop's pacing (on a stepped clock)."""

from __future__ import annotations

import socket
import threading
import time

import cv2
import numpy as np
import pytest
from pymavlink.dialects.v20 import all as mav

from simbridge.autopilot.autopilot import Autopilot
from simbridge.cli.main import build_parser
from simbridge.cli.options import open_video
from simbridge.mavlink.link import MavlinkLink
from simbridge.realtime.loop import RealtimeLoop
from simbridge.realtime.video import MjpegServer
from simbridge.sensors.camera import Camera, CameraParams
from simbridge.world.floor import FloorMap
from simbridge.world.track import builtin_track
from tests.support.clock import SteppedClock
from tests.support.ports import free_port


@pytest.mark.realtime
def test_corrupt_datagrams_are_counted_and_good_ones_still_parse() -> None:
    port = free_port(socket.SOCK_DGRAM)
    link = MavlinkLink(f"udpin:127.0.0.1:{port}", sysid=1)
    try:
        client = mav.MAVLink(None, srcSystem=255, srcComponent=190)
        good = mav.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(client)
        bad_crc = bytearray(good)
        bad_crc[-1] ^= 0xFF
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            for junk in (b"\x00\xff garbage \xfd\xfd\xfd", bytes(bad_crc), b"\xfd", good):
                s.sendto(junk, ("127.0.0.1", port))
            time.sleep(0.05)
            msgs = link.poll()
        assert [m.get_type() for m in msgs] == ["HEARTBEAT"]
        assert link.stats.corrupt >= 2
    finally:
        link.close()


@pytest.mark.realtime
def test_vehicle_packets_use_mavlink2_and_a_sequence_per_component() -> None:
    port = free_port(socket.SOCK_DGRAM)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as rx:
        rx.bind(("127.0.0.1", port))
        rx.settimeout(1.0)
        link = MavlinkLink(f"udpout:127.0.0.1:{port}", sysid=1)
        try:
            hb = mav.MAVLink_heartbeat_message(2, 12, 1, 0, 3, 3)
            for compid in (1, 100, 1, 100, 1):
                link.send(hb, compid)
            raw = [rx.recv(1024) for _ in range(5)]
        finally:
            link.close()
    assert all(r[0] == 0xFD for r in raw), "not MAVLink 2 framing"
    parser = mav.MAVLink(None)
    got = [parser.parse_buffer(r)[0] for r in raw]
    assert [(m.get_srcComponent(), m.get_seq()) for m in got] == [
        (1, 0), (100, 0), (1, 1), (100, 1), (1, 2)
    ]


@pytest.mark.realtime
def test_tcpin_link_accepts_a_new_client_after_one_leaves() -> None:
    port = free_port()
    link = MavlinkLink(f"tcpin:127.0.0.1:{port}", sysid=1)
    client = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    ping = mav.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3)
    try:
        for _ in range(2):
            with socket.create_connection(("127.0.0.1", port), timeout=1.0) as c:
                got: list[mav.MAVLink_message] = []
                deadline = time.monotonic() + 1.0
                while not got and time.monotonic() < deadline:
                    c.sendall(ping.pack(client))
                    got = link.poll()
                    time.sleep(0.02)
                assert got and got[0].get_type() == "HEARTBEAT"
                link.send(ping, 1)
                assert c.recv(1024)[:1] == b"\xfd"
        # the second client was only served because the link noticed the first one leave
    finally:
        link.close()


@pytest.mark.realtime
def test_mjpeg_stream_opens_in_opencv_and_shows_the_published_frame() -> None:
    frame = np.full((120, 160, 3), 128, np.uint8)
    frame[:, 70:90] = (255, 0, 0)  # a red band, RGB
    with MjpegServer(port=0) as server:
        stop = threading.Event()

        def publish() -> None:
            while not stop.is_set():
                server.publish_rgb(frame, 0.0)
                time.sleep(0.05)

        threading.Thread(target=publish, daemon=True).start()
        try:
            cap = cv2.VideoCapture(server.stream_url, cv2.CAP_FFMPEG)
            assert cap.isOpened(), server.stream_url
            ok, bgr = cap.read()
            cap.release()
        finally:
            stop.set()
    assert ok and bgr.shape == (120, 160, 3)
    assert bgr[60, 80, 2] > 200 and bgr[60, 80, 1] < 60  # red survives JPEG, BGR order
    assert abs(int(bgr[60, 10, 0]) - 128) < 10


@pytest.mark.realtime
@pytest.mark.parametrize("subcommand", ["serve", "camera"])
def test_wildcard_bind_advertises_the_video_host(
    subcommand: str, caplog: pytest.LogCaptureFixture
) -> None:
    parser = build_parser()
    base = [subcommand, "--bind", "0.0.0.0", "--video-port", "0"]
    if subcommand == "camera":
        base += ["--follow", "udpin:127.0.0.1:14550"]
    with open_video(parser.parse_args([*base, "--video-host", "192.0.2.7"])) as server:
        assert server.stream_url == f"http://192.0.2.7:{server.port}/stream.mjpg"
        with socket.create_connection(("127.0.0.1", server.port), timeout=2):
            pass  # served on every interface, loopback included
    assert "--video-host" not in caplog.text
    with open_video(parser.parse_args(base)) as server:
        assert server.stream_url.startswith("http://127.0.0.1:")
    assert "--video-host" in caplog.text  # told why a remote client cannot open that URL


def test_realtime_loop_steps_fixed_and_renders_at_the_camera_rate() -> None:
    clock = SteppedClock()
    ap = Autopilot()
    camera = Camera(CameraParams(), FloorMap(builtin_track()))
    frames: list[float] = []
    loop = RealtimeLoop(ap, None, camera, lambda f, t: frames.append(t), clock=clock.now,
                        sleep=clock.sleep)
    stats = loop.run(threading.Event(), duration_s=1.0)
    assert stats.steps == 200 and ap.t_s == pytest.approx(1.0)
    assert frames == pytest.approx([0.0, 0.2, 0.4, 0.6, 0.8, 1.0])


def test_realtime_loop_drops_a_backlog_instead_of_racing_through_it() -> None:
    clock = [0.0]
    jumped = [False]

    def sleep(s: float) -> None:
        clock[0] += s + (3.0 if not jumped[0] and clock[0] > 0.5 else 0.0)  # a 3 s stall
        jumped[0] = jumped[0] or clock[0] > 3.0

    ap = Autopilot()
    loop = RealtimeLoop(ap, None, clock=lambda: clock[0], sleep=sleep)
    stats = loop.run(threading.Event(), duration_s=2.0)
    assert stats.dropped_s == pytest.approx(3.0, abs=0.1)
    assert stats.steps == 400  # every step still taken, at the fixed dt
