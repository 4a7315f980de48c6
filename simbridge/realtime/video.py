"""The simulated camera's frames as MJPEG over HTTP, the way IP cameras serve them.

Endpoints (all GET):

* ``/stream.mjpg``: ``multipart/x-mixed-replace; boundary=frame``; one JPEG part per new frame,
  each with ``Content-Type`` and ``Content-Length`` headers (what FFmpeg's mpjpeg demuxer, and so
  ``cv2.VideoCapture``, reads). A new client gets the latest frame at once, then every new one.
* ``/frame.jpg``: the latest frame as one JPEG (503 until the first frame exists).
* ``/``: a tiny HTML page showing the stream, for a person with a browser.

:meth:`MjpegServer.set_connected` (False) plays a camera that went away: the stream closes every
client and answers new requests 503 until it is set True again (``--camera-fault disconnect``).

The server runs in its own daemon threads (one per client); :meth:`MjpegServer.publish_rgb` is
called from the simulation loop and only encodes the frame and wakes the clients. It binds to
127.0.0.1 unless told otherwise; port 0 picks a free port (see :attr:`MjpegServer.port`).
"""

from __future__ import annotations

import logging
import threading
from dataclasses import dataclass
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import cv2
import numpy as np
from numpy.typing import NDArray

from redline_mavlink.hosts import is_wildcard

log = logging.getLogger(__name__)

BOUNDARY = "frame"
STREAM_PATH = "/stream.mjpg"
FRAME_PATH = "/frame.jpg"
_CLIENT_WAIT_S = 0.5  # a streaming client re-checks for shutdown at least this often

_PAGE = """<!doctype html><html><head><title>simbridge camera</title></head>
<body style="background:#222;color:#ddd;font-family:sans-serif">
<p>simbridge camera: <code>{stream}</code></p>
<img src="{stream}" style="width:640px;image-rendering:pixelated"></body></html>
"""


class VideoError(RuntimeError):
    """The video server cannot start (port taken) or was given a bad frame."""


@dataclass(frozen=True)
class JpegFrame:
    """One encoded frame and its sequence number (1 for the first)."""

    seq: int
    t_s: float
    jpeg: bytes


class _FrameBox:
    """The latest frame, and a condition to wait for the next one."""

    def __init__(self) -> None:
        self._cond = threading.Condition()
        self._frame: JpegFrame | None = None
        self._closed = False
        self._connected = True

    def put(self, frame: JpegFrame) -> None:
        with self._cond:
            self._frame = frame
            self._cond.notify_all()

    def latest(self) -> JpegFrame | None:
        with self._cond:
            return self._frame

    def wait_newer(self, seq: int, timeout_s: float) -> JpegFrame | None:
        """The latest frame if newer than ``seq`` (waiting up to ``timeout_s``), else None."""
        with self._cond:
            self._cond.wait_for(
                lambda: self._closed or not self._connected
                or (self._frame is not None and self._frame.seq > seq),
                timeout=timeout_s,
            )
            if not self.serving or self._frame is None or self._frame.seq <= seq:
                return None
            return self._frame

    def close(self) -> None:
        with self._cond:
            self._closed = True
            self._cond.notify_all()

    def set_connected(self, connected: bool) -> bool:
        """Connect or disconnect the stream; True if that changed it."""
        with self._cond:
            if self._connected == connected:
                return False
            self._connected = connected
            self._cond.notify_all()
            return True

    @property
    def serving(self) -> bool:
        """Neither closed nor disconnected (the condition's lock may be held: it is an RLock)."""
        with self._cond:
            return not self._closed and self._connected


class _Server(ThreadingHTTPServer):
    daemon_threads = True  # a stuck client never keeps the process alive
    allow_reuse_address = True
    box: _FrameBox


class _Handler(BaseHTTPRequestHandler):
    server: _Server
    protocol_version = "HTTP/1.0"  # one request per connection; the stream ends with it

    def do_GET(self) -> None:
        path = self.path.split("?", 1)[0]
        if path in (STREAM_PATH, FRAME_PATH) and not self.server.box.serving:
            self._reply(HTTPStatus.SERVICE_UNAVAILABLE, "text/plain", b"camera disconnected\n")
        elif path == STREAM_PATH:
            self._stream()
        elif path == FRAME_PATH:
            self._frame()
        elif path in ("/", "/index.html"):
            body = _PAGE.format(stream=STREAM_PATH).encode()
            self._reply(HTTPStatus.OK, "text/html; charset=utf-8", body)
        else:
            self._reply(HTTPStatus.NOT_FOUND, "text/plain", b"not found: try /stream.mjpg\n")

    def _reply(self, status: HTTPStatus, content_type: str, body: bytes) -> None:
        self.send_response(status)
        self.send_header("Content-Type", content_type)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-cache")
        self.end_headers()
        self.wfile.write(body)

    def _frame(self) -> None:
        frame = self.server.box.latest()
        if frame is None:
            self._reply(HTTPStatus.SERVICE_UNAVAILABLE, "text/plain", b"no frame yet\n")
        else:
            self._reply(HTTPStatus.OK, "image/jpeg", frame.jpeg)

    def _stream(self) -> None:
        box = self.server.box
        self.send_response(HTTPStatus.OK)
        self.send_header("Content-Type", f"multipart/x-mixed-replace; boundary={BOUNDARY}")
        self.send_header("Cache-Control", "no-cache, no-store")
        self.send_header("Pragma", "no-cache")
        self.end_headers()
        log.info("video client %s:%d connected", *self.client_address[:2])
        latest = box.latest()
        seq = latest.seq - 1 if latest is not None else 0
        try:
            while box.serving:
                frame = box.wait_newer(seq, _CLIENT_WAIT_S)
                if frame is None:
                    continue
                seq = frame.seq
                head = (
                    f"--{BOUNDARY}\r\nContent-Type: image/jpeg\r\n"
                    f"Content-Length: {len(frame.jpeg)}\r\n\r\n"
                ).encode()
                self.wfile.write(head + frame.jpeg + b"\r\n")
                self.wfile.flush()
        except (BrokenPipeError, ConnectionResetError, TimeoutError):
            pass
        log.info("video client %s:%d left", *self.client_address[:2])

    def log_message(self, format: str, *args: object) -> None:
        log.debug("%s %s", self.address_string(), format % args)


class MjpegServer:
    """A small threaded HTTP server for the camera's frames (see the module docstring)."""

    def __init__(
        self, host: str = "127.0.0.1", port: int = 0, jpeg_quality: int = 90,
        public_host: str | None = None,
    ) -> None:
        """Bind ``host:port``; URLs name ``public_host`` (default: ``host``, or 127.0.0.1 when
        ``host`` is a wildcard address)."""
        if not 1 <= jpeg_quality <= 100:
            raise VideoError(f"jpeg_quality must be in 1..100, got {jpeg_quality}")
        try:
            self._server = _Server((host, port), _Handler)
        except OSError as exc:
            raise VideoError(
                f"cannot serve video on {host}:{port}: {exc.strerror}; "
                "pick another port with --video-port (0 = any free port)"
            ) from exc
        self._server.box = _FrameBox()
        self._quality = jpeg_quality
        self._seq = 0
        self._thread: threading.Thread | None = None
        if public_host is None:
            public_host = "127.0.0.1" if is_wildcard(host) else host
        self.host = public_host

    @property
    def port(self) -> int:
        """The port actually bound (useful with port 0)."""
        return int(self._server.server_address[1])

    @property
    def stream_url(self) -> str:
        """``http://HOST:PORT/stream.mjpg``; cv2.VideoCapture opens it."""
        return f"http://{self.host}:{self.port}{STREAM_PATH}"

    def start(self) -> None:
        """Serve in a daemon thread."""
        if self._thread is not None:
            return
        self._thread = threading.Thread(
            target=self._server.serve_forever, kwargs={"poll_interval": 0.2},
            name="simbridge-video", daemon=True,
        )
        self._thread.start()
        log.info("camera stream at %s", self.stream_url)

    def publish_rgb(self, frame_rgb: NDArray[np.uint8], t_s: float) -> None:
        """Encode an (H, W, 3) RGB frame as JPEG and hand it to every client."""
        if frame_rgb.dtype != np.uint8 or frame_rgb.ndim != 3 or frame_rgb.shape[2] != 3:
            raise VideoError(
                f"expected an (H, W, 3) uint8 RGB frame, got {frame_rgb.dtype} {frame_rgb.shape}"
            )
        bgr = cv2.cvtColor(frame_rgb, cv2.COLOR_RGB2BGR)
        ok, buf = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, self._quality])
        if not ok:
            raise VideoError("JPEG encoding failed")
        self.publish_jpeg(buf.tobytes(), t_s)

    def publish_jpeg(self, jpeg: bytes, t_s: float) -> None:
        """Hand an already encoded JPEG to every client."""
        self._seq += 1
        self._server.box.put(JpegFrame(self._seq, t_s, jpeg))

    def set_connected(self, connected: bool) -> None:
        """False: close every stream client and refuse new ones (503); True: serve again."""
        if self._server.box.set_connected(connected):
            log.warning("camera stream %s", "back" if connected else
                        "disconnected: clients dropped, new ones refused")

    def close(self) -> None:
        """Stop serving and drop every client; idempotent."""
        self._server.box.close()
        if self._thread is not None:
            self._server.shutdown()
            self._thread.join(timeout=2.0)
            self._thread = None
        self._server.server_close()

    def __enter__(self) -> MjpegServer:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
