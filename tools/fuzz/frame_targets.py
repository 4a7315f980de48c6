"""The frames fuzz target: random and truncated frames into the IPS and the camera sources.

The IPS (:class:`companion.core.ips.ImageProcessor`) gets arrays of random shapes, dtypes,
sizes and values (NaN floats, negative ints, views that are not contiguous, 0-size, objects):
each must give a result whose numbers are all finite or a
:class:`~companion.core.ips.FrameError`. The camera source
(:class:`companion.adapters.camera.FrameSource`) opens files of random bytes, JPEG and MJPEG
AVI files truncated or with flipped bytes, and HTTP MJPEG streams serving garbage, truncated
JPEGs or a stream cut off: each must give RGB frames or a
:class:`~companion.adapters.camera.CameraError` within its timeouts.
"""

from __future__ import annotations

import math
import random
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import cv2
import numpy as np

from companion.adapters.camera import CameraError, Frame, FrameSource, SourceParams
from companion.core.ips import FrameError, ImageProcessor, IpsResult
from companion.core.params import IpsParams

from .counts import Counts, Progress, judge
from .mutate import damaged

SIZE = (160, 120)  # the competition camera (README, "Fly")
SOURCE = SourceParams(open_timeout_s=2.0, read_timeout_s=1.0, reopen_delay_s=0.1)  # ours
FIRST_FRAME_S = 2.0  # ours: how long a camera input may take to give its first frame
_DTYPES = (np.uint8, np.int8, np.int16, np.uint16, np.float32, np.float64, np.bool_, object)
_IPS_LIMIT_S = 1.0  # ours: a 160x120 frame takes about 1 ms
_CAMERA_EVERY = 40  # ours: one camera input per 40 IPS frames (a source takes ~0.1-3 s)


def frames(seed: int, count: int, workdir: Path) -> Counts:
    """``count`` frames into the IPS and ``count // 40`` (at least 8) inputs into the camera."""
    counts = Counts("frames")
    rng = np.random.default_rng(seed)
    ips = ImageProcessor(IpsParams(), *SIZE)
    progress = Progress("frames (IPS)", count)
    for i in range(count):
        _ips_one(counts, ips, _frame(rng))
        progress(i + 1)
    cameras = max(8, count // _CAMERA_EVERY)
    progress = Progress("frames (camera)", cameras)
    make = random.Random(seed)
    with _MjpegServer(make) as server:
        for i in range(cameras):
            kind = ("file", "stream")[i % 2]
            source = (str(_bad_file(make, workdir, i)) if kind == "file"
                      else f"http://127.0.0.1:{server.port}/{i}.mjpg")
            _camera_one(counts, source, kind)
            progress(i + 1)
    return counts


def _frame(rng: np.random.Generator) -> object:
    """A valid frame a third of the time, else an array of another shape, dtype or layout."""
    w, h = SIZE
    pick = rng.integers(6)
    if pick <= 1:
        return rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
    if pick == 2:  # the right size, the pixels of a bad kind
        dtype = _DTYPES[rng.integers(len(_DTYPES))]
        values = rng.choice([np.nan, np.inf, -1.0, 1e30, 0.0, 300.0], (h, w, 3))
        with np.errstate(invalid="ignore", over="ignore"):  # NaN cast to int: any value
            return values.astype(dtype)
    if pick == 3:  # a view that is not contiguous, or reversed
        big = rng.integers(0, 256, (2 * h, 2 * w, 3), dtype=np.uint8)
        return big[::2, ::2] if rng.random() < 0.5 else big[:h, :w][::-1, ::-1]
    if pick == 4:  # another shape (0-size included)
        dims = int(rng.integers(0, 5))
        return np.zeros(tuple(int(d) for d in rng.integers(0, 200, dims)), np.uint8)
    return (None, [[0, 0, 0]], b"\xff" * 57600, "frame", 3.5)[int(rng.integers(5))]


def _ips_one(counts: Counts, ips: ImageProcessor, frame: object) -> None:
    counts.sent["IPS frames"] += 1
    result = judge(counts, "IPS", lambda: ips.process(frame),  # type: ignore[arg-type]
                   (FrameError,), _IPS_LIMIT_S)
    if result is not None:
        counts.seen["IPS results"] += 1
        if not _finite(result):
            counts.non_finite["IPS results with a NaN or infinity"] += 1


def _finite(result: IpsResult) -> bool:
    numbers = [*result.error_px, *result.marker_error_px, *(result.vtp_rc or ()),
               *(result.marker_rc or ()), result.bearing_rad or 0.0]
    return all(math.isfinite(v) for v in numbers)


def _jpeg(rng: random.Random) -> bytes:
    w, h = SIZE
    image = np.full((h, w, 3), rng.randrange(256), np.uint8)
    cv2.line(image, (0, rng.randrange(h)), (w - 1, rng.randrange(h)), (0, 0, 255), 15)
    return bytes(cv2.imencode(".jpg", image)[1])


def _bad_file(rng: random.Random, workdir: Path, i: int) -> Path:
    """A damaged JPEG or MJPEG AVI (or random bytes under one of those names)."""
    if rng.random() < 0.5:
        path, data = workdir / f"frame-{i}.jpg", _jpeg(rng)
    else:
        path = workdir / f"video-{i}.avi"
        writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"MJPG"), 5.0, SIZE)
        for _ in range(3):
            image = np.full((SIZE[1], SIZE[0], 3), rng.randrange(256), np.uint8)
            writer.write(image)
        writer.release()
        data = path.read_bytes()
    path.write_bytes(damaged(rng, data))
    return path


def _camera_one(counts: Counts, source: str, kind: str) -> None:
    counts.sent[f"camera {kind}s"] += 1

    def first_frame() -> Frame:
        camera = FrameSource(source, params=SOURCE)
        try:
            return camera.open(FIRST_FRAME_S)
        finally:
            camera.close()

    limit_s = SOURCE.open_timeout_s + FIRST_FRAME_S + SOURCE.read_timeout_s + 2.0
    frame = judge(counts, f"camera {kind}", first_frame, (CameraError,), limit_s)
    if frame is not None:
        counts.seen[f"camera {kind}s that gave frames"] += 1
        if frame.rgb.dtype != np.uint8 or frame.rgb.ndim != 3 or frame.rgb.shape[2] != 3:
            counts.crashes[f"camera {kind}: a frame that is not RGB {frame.rgb.shape}"] += 1


class _MjpegServer:
    """An HTTP server on 127.0.0.1 whose every request gets a hostile MJPEG stream: parts of
    garbage, truncated or damaged JPEGs, a few good ones, wrong headers; then it hangs up."""

    def __init__(self, rng: random.Random) -> None:
        self.rng = rng
        self.lock = threading.Lock()
        outer = self

        class Handler(BaseHTTPRequestHandler):
            def do_GET(self) -> None:
                with outer.lock:
                    parts = outer.stream()
                try:
                    self.send_response(200)
                    self.send_header("Content-Type", "multipart/x-mixed-replace; boundary=frame")
                    self.end_headers()
                    for part in parts:
                        self.wfile.write(part)
                        time.sleep(0.02)
                except OSError:
                    pass

            def log_message(self, *args: object) -> None:
                pass

        self.server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.server.daemon_threads = True
        self.port = int(self.server.server_address[1])

    def stream(self) -> list[bytes]:
        rng = self.rng
        parts = []
        for _ in range(rng.randrange(1, 8)):
            body = damaged(rng, _jpeg(rng)) if rng.random() < 0.8 else _jpeg(rng)
            length = len(body) if rng.random() < 0.7 else rng.randrange(10**6)
            parts.append(b"--frame\r\nContent-Type: image/jpeg\r\nContent-Length: "
                         + str(length).encode() + b"\r\n\r\n" + body + b"\r\n")
        if rng.random() < 0.3:
            parts.append(rng.randbytes(rng.randrange(1, 5000)))
        return parts

    def __enter__(self) -> _MjpegServer:
        threading.Thread(target=self.server.serve_forever, name="fuzz-mjpeg",
                         daemon=True).start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.server.shutdown()
        self.server.server_close()
