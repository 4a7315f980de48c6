"""Where frames come from: a camera device, a stream URL, a video file, or the MAVLink camera.

``--camera`` takes a device index (``0``) or node (``/dev/video0``), a URL (``http://...`` MJPEG,
``rtsp://...``) or a video file; cv2.VideoCapture opens all of them (FFmpeg for URLs and files,
with open and read timeouts). With no ``--camera`` the vehicle's MAVLink camera components are
asked for their video stream (CAMERA_INFORMATION / VIDEO_STREAM_INFORMATION) and its ``uri`` is
opened: see :meth:`companion.adapters.vehicle_link.VehicleLink.video_stream_uris`.

A :class:`FrameSource` reads in its own thread and keeps only the newest frame, converted from
OpenCV's BGR to RGB, with its sequence number and arrival time on the runtime's clock. When the
stream stalls or drops, the reader reopens it; the mission notices stopped frames by their
timestamps. Video files play at their own frame rate, once.
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

from companion.adapters.vehicle_link import VehicleLink
from companion.clock import Clock, WallClock

log = logging.getLogger(__name__)


class CameraError(RuntimeError):
    """A camera that cannot be found, opened, or gives no frames."""


@dataclass(frozen=True)
class SourceParams:
    """Timeouts of the frame reader."""

    open_timeout_s: float = 5.0  # FFmpeg open (connect + probe); ours
    read_timeout_s: float = 2.0  # FFmpeg read: longer than the mission's 1 s frame timeout
    reopen_delay_s: float = 0.5  # between attempts to reopen a dropped stream; ours
    file_fps: float = 5.0  # pace for a video file that does not say its rate (competition 5 Hz)

    def __post_init__(self) -> None:
        if min(self.open_timeout_s, self.read_timeout_s, self.file_fps) <= 0:
            raise ValueError("timeouts and file_fps must be > 0")
        if self.reopen_delay_s < 0:
            raise ValueError("reopen_delay_s must be >= 0")


@dataclass(frozen=True)
class Frame:
    """One RGB frame (H, W, 3) uint8, numbered from 1, and when it arrived (runtime clock)."""

    seq: int
    t_s: float
    rgb: NDArray[np.uint8]


def parse_source(spec: str) -> int | str:
    """A device index for "0".."99", else the string (device node, URL or file)."""
    text = spec.strip()
    return int(text) if text.isdigit() and len(text) <= 2 else text


def _is_file(source: int | str) -> bool:
    return isinstance(source, str) and "://" not in source and not source.startswith("/dev/")


class FrameSource:
    """The newest frame of one cv2.VideoCapture source, read in a daemon thread.

    ``clock`` stamps each frame's arrival. The waits are on the wall clock: the capture's reads
    block in real time, :meth:`open` and :meth:`wait_newer` wait for the reader thread, and
    the pace of a video file and the delay before a reopen wait on the stop event, so that
    :meth:`close` cuts them short.
    """

    def __init__(self, source: int | str, clock: Clock | None = None,
                 params: SourceParams | None = None) -> None:
        self.source = source
        self.params = params or SourceParams()
        self._clock = clock or WallClock()
        self._lock = threading.Lock()
        self._new_frame = threading.Condition(self._lock)
        self._frame: Frame | None = None
        self._first = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._cap: cv2.VideoCapture | None = None
        self._is_file = _is_file(source)

    @property
    def description(self) -> str:
        return f"camera {self.source!r}"

    def _open_capture(self) -> cv2.VideoCapture:
        p = self.params
        if isinstance(self.source, int) or self.source.startswith("/dev/"):
            cap = cv2.VideoCapture(self.source)
        else:
            cap = cv2.VideoCapture(self.source, cv2.CAP_FFMPEG, [
                cv2.CAP_PROP_OPEN_TIMEOUT_MSEC, int(p.open_timeout_s * 1000),
                cv2.CAP_PROP_READ_TIMEOUT_MSEC, int(p.read_timeout_s * 1000)])
        if not cap.isOpened():
            cap.release()
            raise CameraError(self._cannot_open_hint())
        return cap

    def _cannot_open_hint(self) -> str:
        src = self.source
        if self._is_file:
            if not Path(str(src)).exists():
                return f"no such video file {src!r}"
            return (f"cannot open video file {src!r}: not a video or image FFmpeg can decode "
                    "(damaged, truncated, or another format)")
        if isinstance(src, int) or str(src).startswith("/dev/"):
            return (f"cannot open camera device {src!r}: check it exists (v4l2-ctl "
                    "--list-devices) and that no other program uses it")
        return (f"cannot open video stream {src!r} within {self.params.open_timeout_s:.0f} s: "
                "check the URL, that the server runs, and that this machine can reach it")

    def open(self, first_frame_timeout_s: float = 5.0) -> Frame:
        """Open the source and wait for its first frame; raises :class:`CameraError`."""
        self._cap = self._open_capture()
        self._thread = threading.Thread(target=self._read_loop, name="camera-reader",
                                        daemon=True)
        self._thread.start()
        if not self._first.wait(first_frame_timeout_s):
            self.close()
            raise CameraError(f"{self.description} opened but gave no frame within "
                              f"{first_frame_timeout_s:.0f} s")
        frame = self.latest()
        assert frame is not None
        log.info("%s: %dx%d frames", self.description, frame.rgb.shape[1], frame.rgb.shape[0])
        return frame

    def latest(self) -> Frame | None:
        """The newest frame, or None before the first."""
        with self._lock:
            return self._frame

    def wait_newer(self, seq: int, timeout_s: float) -> bool:
        """Wait up to ``timeout_s`` for a frame other than ``seq``; True if there is one."""
        with self._new_frame:
            return self._new_frame.wait_for(
                lambda: self._frame is not None and self._frame.seq != seq, max(0.0, timeout_s)
            )

    def close(self) -> None:
        """Stop the reader (it may take up to the read timeout to notice) and release."""
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=self.params.read_timeout_s + 1.0)
        self._thread = None

    def _read_loop(self) -> None:
        cap, seq, failing = self._cap, 0, False
        period = 0.0
        if self._is_file and cap is not None:
            fps = cap.get(cv2.CAP_PROP_FPS)
            period = 1.0 / (fps if fps and fps > 0 else self.params.file_fps)
        next_s = time.monotonic()
        try:
            while not self._stop.is_set():
                if cap is None:
                    cap = self._reopen()
                    continue
                ok, bgr = cap.read()
                if not ok or bgr is None:
                    if self._is_file:
                        log.warning("%s: end of the video file; no more frames", self.description)
                        return
                    if not failing:
                        log.warning("%s: no frame (stream stalled or closed); reopening",
                                    self.description)
                    failing = True
                    cap.release()
                    cap = None
                    continue
                if failing:
                    log.info("%s: frames again", self.description)
                    failing = False
                rgb: NDArray[np.uint8] = np.asarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), np.uint8)
                seq += 1
                with self._new_frame:
                    self._frame = Frame(seq, self._clock.now(), rgb)
                    self._new_frame.notify_all()
                self._first.set()
                if period:
                    next_s += period
                    self._stop.wait(max(0.0, next_s - time.monotonic()))
        finally:
            if cap is not None:
                cap.release()

    def _reopen(self) -> cv2.VideoCapture | None:
        if self._stop.wait(self.params.reopen_delay_s):
            return None
        try:
            return self._open_capture()
        except CameraError as exc:
            log.debug("%s", exc)
            return None


def open_camera(spec: str | None, link: VehicleLink | None, clock: Clock | None = None,
                params: SourceParams | None = None, discovery_timeout_s: float = 5.0,
                first_frame_timeout_s: float = 5.0) -> tuple[FrameSource, Frame]:
    """Open ``spec`` or, when it is None, the stream the vehicle's MAVLink camera advertises."""
    if spec is not None:
        source = FrameSource(parse_source(spec), clock, params)
        return source, source.open(first_frame_timeout_s)
    if link is None:
        raise CameraError("no --camera given and no vehicle link to discover one through")
    uris = link.video_stream_uris(discovery_timeout_s)
    if not uris:
        raise CameraError("no --camera given and no MAVLink camera advertised a video stream "
                          f"within {discovery_timeout_s:.0f} s (asked components 100..105 for "
                          "VIDEO_STREAM_INFORMATION); pass --camera DEVICE|URL|FILE")
    errors = []
    for uri in uris:
        log.info("MAVLink camera advertises %s", uri)
        source = FrameSource(uri, clock, params)
        try:
            return source, source.open(first_frame_timeout_s)
        except CameraError as exc:
            errors.append(str(exc))
    raise CameraError("the advertised video stream(s) did not open: " + "; ".join(errors))
