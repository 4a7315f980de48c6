"""Frame sources: an MJPEG stream over real HTTP, a video file, and MAVLink camera discovery,
all decoded by the real cv2.VideoCapture (realtime: real HTTP, frames paced by the wall clock)."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

from companion.adapters.camera import (
    CameraError,
    FrameSource,
    SourceParams,
    open_camera,
    parse_source,
)

RED_RGB = (220, 20, 30)


def _jpeg(rgb: tuple[int, int, int], k: int) -> bytes:
    frame = np.zeros((120, 160, 3), np.uint8)
    frame[:] = rgb
    frame[:8, (k % 16) * 10:(k % 16) * 10 + 10] = 255  # changes every frame
    ok, buf = cv2.imencode(".jpg", cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
    assert ok
    return buf.tobytes()


class _Mjpeg(ThreadingHTTPServer):
    daemon_threads = True
    flowing: threading.Event
    closing: threading.Event


class _Handler(BaseHTTPRequestHandler):
    server: _Mjpeg

    def do_GET(self) -> None:
        self.send_response(200)
        self.send_header("Content-Type", "multipart/x-mixed-replace; boundary=frame")
        self.end_headers()
        k = 0
        while not self.server.closing.is_set():
            if self.server.flowing.is_set():
                jpg = _jpeg(RED_RGB, k)
                self.wfile.write(b"--frame\r\nContent-Type: image/jpeg\r\nContent-Length: "
                                 + str(len(jpg)).encode() + b"\r\n\r\n" + jpg + b"\r\n")
                k += 1
            time.sleep(0.05)

    def log_message(self, format: str, *args: object) -> None:
        pass


@pytest.fixture
def mjpeg() -> Iterator[_Mjpeg]:
    server = _Mjpeg(("127.0.0.1", 0), _Handler)
    server.flowing, server.closing = threading.Event(), threading.Event()
    server.flowing.set()
    threading.Thread(target=server.serve_forever, daemon=True).start()
    yield server
    server.closing.set()
    server.shutdown()
    server.server_close()


def _url(server: _Mjpeg) -> str:
    return f"http://127.0.0.1:{server.server_address[1]}/stream.mjpg"


@pytest.mark.realtime
def test_mjpeg_stream_gives_rgb_frames_with_rising_numbers(mjpeg: _Mjpeg) -> None:
    source = FrameSource(_url(mjpeg))
    try:
        first = source.open(5.0)
        assert first.rgb.shape == (120, 160, 3) and first.rgb.dtype == np.uint8
        r, g, b = first.rgb[60, 80].astype(int)
        assert r > 180 and g < 60 and b < 70, "channels must be RGB, not OpenCV's BGR"
        time.sleep(0.3)
        later = source.latest()
        assert later is not None and later.seq > first.seq and later.t_s > first.t_s
    finally:
        source.close()


@pytest.mark.realtime
def test_stalled_stream_stops_the_frames_and_recovers(mjpeg: _Mjpeg) -> None:
    params = SourceParams(read_timeout_s=0.5, reopen_delay_s=0.1)
    source = FrameSource(_url(mjpeg), params=params)
    try:
        source.open(5.0)
        mjpeg.flowing.clear()
        time.sleep(0.3)
        stalled = source.latest()
        time.sleep(0.5)
        assert source.latest() == stalled  # no new frame: the mission sees the stop by t_s
        mjpeg.flowing.set()
        deadline = time.monotonic() + 5.0
        while (f := source.latest()) is not None and stalled is not None and \
                f.seq == stalled.seq and time.monotonic() < deadline:
            time.sleep(0.05)
        assert f is not None and stalled is not None and f.seq > stalled.seq
    finally:
        source.close()


@pytest.mark.realtime
def test_video_file_plays_at_its_frame_rate_then_stops(tmp_path: Path) -> None:
    path = tmp_path / "clip.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"MJPG"), 20.0, (160, 120))
    frame = np.zeros((120, 160, 3), np.uint8)
    frame[:] = RED_RGB
    for _ in range(6):
        writer.write(cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
    writer.release()
    source = FrameSource(str(path))
    try:
        first = source.open(2.0)
        assert first.rgb[60, 80, 0] > 180  # red is red
        time.sleep(0.6)  # 6 frames at 20 fps take 0.3 s
        last = source.latest()
        assert last is not None and last.seq == 6
    finally:
        source.close()


def test_a_missing_file_says_so() -> None:
    with pytest.raises(CameraError, match="no such video file"):
        FrameSource("/nonexistent/clip.avi").open(1.0)


def test_a_file_that_is_not_a_video_says_so(tmp_path: Path) -> None:
    """Found by redline-fuzz: a damaged file was reported as a stream ("check the URL")."""
    path = tmp_path / "clip.avi"
    path.write_bytes(b"RIFF\x00\x00garbage" * 10)
    with pytest.raises(CameraError, match=r"cannot open video file .* not a video"):
        FrameSource(str(path)).open(1.0)


@pytest.mark.realtime  # OpenCV's FFmpeg connects (in C, where the fast tier's guard cannot see)
def test_a_dead_url_says_what_to_check() -> None:
    with pytest.raises(CameraError, match="check the URL"):
        FrameSource("http://127.0.0.1:9/stream.mjpg", params=SourceParams(open_timeout_s=1)
                    ).open(1.0)


def test_parse_source() -> None:
    assert parse_source("0") == 0 and parse_source(" 2 ") == 2
    assert parse_source("/dev/video1") == "/dev/video1"
    assert parse_source("rtsp://cam/1") == "rtsp://cam/1"


class _Link:
    def __init__(self, uris: list[str]) -> None:
        self.uris = uris

    def video_stream_uris(self, timeout_s: float) -> list[str]:
        return self.uris


@pytest.mark.realtime
def test_no_camera_given_opens_the_stream_the_vehicle_advertises(mjpeg: _Mjpeg) -> None:
    link: Any = _Link([_url(mjpeg)])
    source, first = open_camera(None, link)
    try:
        assert first.rgb.shape == (120, 160, 3)
    finally:
        source.close()


def test_no_camera_given_and_none_advertised_says_pass_camera() -> None:
    link: Any = _Link([])
    with pytest.raises(CameraError, match="pass --camera"):
        open_camera(None, link, discovery_timeout_s=0.1)
