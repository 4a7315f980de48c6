"""Each camera fault reaches a real MJPEG client: OpenCV reads the stream of an MjpegServer fed
through the fault stage on the wall clock, and sees black, white, frozen, dropped, late frames
and a stream that closes, refuses, then serves again."""

from __future__ import annotations

import threading
import time

import cv2
import numpy as np
import pytest

from simbridge.realtime.video import MjpegServer
from simbridge.sensors.camera_faults import CameraFaultStage, camera_fault_arg

FRAME_S = 0.05  # 20 Hz, so that every window holds several frames
FAULTS = ["black:0.5:0.5", "white:1:0.5", "freeze:1.5:0.5", "drop:2:0.5:100",
          "disconnect:2.5:0.75", "latency:3.5:0.5:300"]
END_S = 4.5


def _level(i: int) -> int:
    return 20 + 2 * (i % 100)  # the frame's number as a grey level, never 0 or 255


def _publish(server: MjpegServer, t0: float, captured: dict[int, float],
             stop: threading.Event) -> None:
    stage = CameraFaultStage([camera_fault_arg(f) for f in FAULTS], 0)
    i = 0
    while not stop.is_set():
        now = time.monotonic() - t0
        delivered = []
        if now >= i * FRAME_S:
            delivered.append((now, np.full((24, 32, 3), _level(i), np.uint8)))
            captured[_level(i)] = now
            i += 1
        for t, frame in stage.step(now, True, delivered):
            server.publish_rgb(frame, t)
        server.set_connected(stage.connected)
        time.sleep(0.005)


@pytest.mark.realtime
def test_every_camera_fault_reaches_an_opencv_client() -> None:
    stop, captured = threading.Event(), {}
    seen: list[tuple[float, int]] = []  # (arrival, grey level)
    failed: list[float] = []  # when the stream was closed or refused
    with MjpegServer() as server:
        t0 = time.monotonic()
        threading.Thread(target=_publish, args=(server, t0, captured, stop), daemon=True).start()
        try:
            cap = cv2.VideoCapture(server.stream_url, cv2.CAP_FFMPEG)
            while time.monotonic() - t0 < END_S:
                ok, bgr = cap.read() if cap.isOpened() else (False, None)
                now = time.monotonic() - t0
                if ok:
                    seen.append((now, int(np.median(bgr))))
                    continue
                failed.append(now)
                cap.release()
                time.sleep(0.05)
                cap = cv2.VideoCapture(server.stream_url, cv2.CAP_FFMPEG)
            cap.release()
        finally:
            stop.set()

    def levels(start: float, end: float) -> list[int]:
        return [v for t, v in seen if start + 0.1 <= t < end]

    assert levels(0.5, 1.0) and all(v <= 3 for v in levels(0.5, 1.0))  # black
    assert levels(1.0, 1.5) and all(v >= 252 for v in levels(1.0, 1.5))  # white
    frozen = levels(1.5, 2.0)
    assert len(frozen) >= 5 and max(frozen) - min(frozen) <= 2  # the same frame again
    assert not levels(2.0, 2.5)  # all dropped
    assert failed and all(2.45 <= t < 3.4 for t in failed)  # closed, refused, then back
    assert levels(3.3, 3.5)
    late = [t - captured[min(captured, key=lambda k: abs(k - v))] for t, v in seen
            if 3.7 <= t < 4.0]
    assert late and all(0.25 <= d < 0.45 for d in late)  # 300 ms later than the others
    on_time = [t - captured[min(captured, key=lambda k: abs(k - v))] for t, v in seen if t < 0.5]
    assert on_time and max(on_time) < 0.15
