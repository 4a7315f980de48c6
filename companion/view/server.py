"""The live view's web server (``companion run --view [HOST:]PORT``): one self-contained page
(``page.html``: inline script and style, nothing from the internet) and the flight's updates as
server-sent events.

Routes: ``/`` the page; ``/events`` a ``text/event-stream`` of JSON updates (mission state and
reason, position and setpoint, the path since the last update, frame rate and latency, and the
newest camera frame with the IPS overlay and mask as a JPEG when there is a new one) at
``rate_hz``; ``/state.json`` one update without the frame; ``/frame.jpg`` the newest frame.

The server runs in its own threads (the standard library's ``ThreadingHTTPServer``): it reads
the :class:`~companion.view.live.LiveFeed` and draws and encodes there, never in the flight loop.
A frame is encoded once, whatever the number of pages open (docs/design.md, "Live views").
"""

from __future__ import annotations

import base64
import json
import logging
import socket
import threading
import time
from dataclasses import dataclass
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from typing import Any

import cv2
import numpy as np

from companion.view.live import LiveFeed
from companion.view.overlay import camera_and_mask
from redline_mavlink.hosts import is_wildcard, wildcard_warning

log = logging.getLogger(__name__)

DEFAULT_HOST = "127.0.0.1"  # README, "Hostile input, signing, listening addresses"


@dataclass(frozen=True)
class ViewParams:
    """What the page gets, and how often."""

    rate_hz: float = 20.0  # updates a second to each open page (docs/design.md: >= 10)
    scale: int = 2  # frames enlarged this many times (160x120 -> 320x240) before drawing (the
    # page shows them 1.5 times larger; 3 costs about twice the CPU; ours)
    jpeg_quality: int = 80  # of the frames sent (OpenCV's 0..100)

    def __post_init__(self) -> None:
        if not 1.0 <= self.rate_hz <= 100.0:
            raise ValueError(f"view rate {self.rate_hz} Hz not in 1..100")
        if not 1 <= self.scale <= 8 or not 10 <= self.jpeg_quality <= 100:
            raise ValueError("scale must be in 1..8 and jpeg_quality in 10..100")


def parse_address(text: str, default_host: str = DEFAULT_HOST) -> tuple[str, int]:
    """``[HOST:]PORT`` (``[::1]:8080`` for an IPv6 host) as (host, port); port 0: any free one."""
    host, sep, port = text.strip().rpartition(":")
    if not sep:
        host = default_host
    host = host.strip("[]") if sep else host
    if not port.isdigit() or not 0 <= int(port) <= 65535:
        raise ValueError(f"expected [HOST:]PORT, e.g. 8080 or 0.0.0.0:8080, got {text!r}")
    return host, int(port)


class FrameEncoder:
    """The newest frame as a JPEG of camera | mask, encoded once per frame, on demand."""

    def __init__(self, feed: LiveFeed, params: ViewParams) -> None:
        self._feed = feed
        self._params = params
        self._lock = threading.Lock()
        self._call = -1
        self._jpeg: bytes | None = None

    def latest(self) -> tuple[int, bytes | None]:
        """(the frame's call number, its JPEG); (-1, None) before the first frame."""
        record = self._feed.frame
        with self._lock:
            if record is not None and record.call != self._call:
                if record.result is not None:
                    panel = camera_and_mask(record.rgb, record.result, self._params.scale)
                else:  # rejected by the IPS: the frame as it came
                    panel = np.ascontiguousarray(record.rgb)
                ok, buf = cv2.imencode(".jpg", cv2.cvtColor(panel, cv2.COLOR_RGB2BGR),
                                       [cv2.IMWRITE_JPEG_QUALITY, self._params.jpeg_quality])
                self._call, self._jpeg = record.call, bytes(buf) if ok else None
            return self._call, self._jpeg


def _path_rows(feed: LiveFeed, start: int) -> tuple[list[list[float]], int]:
    """The path samples from index ``start`` on, each [t, N, E, D, sp N, sp E, sp D] (mm)."""
    new = feed.path[start:]
    rows = [[round(p.t_s, 3), *(round(v, 3) for v in (*p.position_ned_m, *p.setpoint_ned_m))]
            for p in new]
    return rows, start + len(new)


def view_update(feed: LiveFeed, encoder: FrameEncoder, path_from: int,
                frame_after: int | None) -> tuple[dict[str, Any], int, int]:
    """One update: the feed's status, the path from index ``path_from``, and the frame if newer
    than call ``frame_after`` (None: no frame); returns (update, next path index, frame call)."""
    message = feed.status()
    message["path"], path_next = _path_rows(feed, path_from)
    call = -1
    if frame_after is not None:
        call, jpeg = encoder.latest()
        if jpeg is not None and call != frame_after:
            message["frame"] = "data:image/jpeg;base64," + base64.b64encode(jpeg).decode()
        message["frame_error"] = feed.frame.error if feed.frame is not None else None
    return message, path_next, call


class ViewServer:
    """The page and its event stream for one flight's :class:`LiveFeed`."""

    def __init__(self, feed: LiveFeed, host: str = DEFAULT_HOST, port: int = 0,
                 params: ViewParams | None = None) -> None:
        self.feed = feed
        self.params = params or ViewParams()
        self.encoder = FrameEncoder(feed, self.params)
        self.page = resources.files("companion.view").joinpath("page.html").read_bytes()
        self._closed = threading.Event()
        handler = type("Handler", (_Handler,), {"view": self})
        server = _Server6 if ":" in host else ThreadingHTTPServer
        self._httpd = server((host, port), handler)
        self._httpd.daemon_threads = True
        self._thread: threading.Thread | None = None
        if is_wildcard(host):
            log.warning("%s", wildcard_warning(f"the live view {self.url}"))

    @property
    def url(self) -> str:
        host, port = self._httpd.server_address[:2]
        name = host.decode() if isinstance(host, bytes) else str(host)
        shown = f"[{name}]" if ":" in name else name
        return f"http://{shown}:{port}/"

    def start(self) -> ViewServer:
        self._thread = threading.Thread(target=self._httpd.serve_forever, name="live-view",
                                        kwargs={"poll_interval": 0.2}, daemon=True)
        self._thread.start()
        log.info("live view: %s", self.url)
        return self

    def close(self) -> None:
        self._closed.set()
        if self._thread is not None:
            self._httpd.shutdown()
            self._thread.join(timeout=2.0)
        self._httpd.server_close()

    def stream(self, handler: _Handler) -> None:
        """Write updates to one page until it goes away or the server closes."""
        period = 1.0 / self.params.rate_hz
        path_next, frame_call, steps_seen, next_s = 0, -1, -1, time.monotonic()
        while not self._closed.is_set():
            if self.feed.steps != steps_seen or self.feed.frame_call() != frame_call:
                steps_seen = self.feed.steps
                message, path_next, frame_call = view_update(self.feed, self.encoder, path_next,
                                                             frame_call)
                data = b"data: " + json.dumps(message, separators=(",", ":")).encode() + b"\n\n"
            else:
                data = b": idle\n\n"  # a comment: keeps the connection, and finds a closed one
            try:
                handler.wfile.write(data)
                handler.wfile.flush()
            except OSError:  # the page was closed
                return
            next_s = max(next_s + period, time.monotonic())
            self._closed.wait(next_s - time.monotonic())


class _Server6(ThreadingHTTPServer):
    address_family = socket.AF_INET6


class _Handler(BaseHTTPRequestHandler):
    view: ViewServer
    protocol_version = "HTTP/1.1"

    def log_message(self, format: str, *args: Any) -> None:
        log.debug("%s %s", self.address_string(), format % args)

    def _send(self, body: bytes, kind: str, status: int = 200) -> None:
        self.send_response(status)
        self.send_header("Content-Type", kind)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        self.wfile.write(body)

    def do_GET(self) -> None:
        route = self.path.split("?")[0]
        view = self.view
        if route in ("/", "/index.html"):
            self._send(view.page, "text/html; charset=utf-8")
        elif route == "/state.json":
            message = view_update(view.feed, view.encoder, 0, None)[0]
            self._send(json.dumps(message).encode(), "application/json")
        elif route == "/frame.jpg":
            jpeg = view.encoder.latest()[1]
            if jpeg is None:
                self._send(b"no frame yet\n", "text/plain", 503)
            else:
                self._send(jpeg, "image/jpeg")
        elif route == "/events":
            self.send_response(200)
            self.send_header("Content-Type", "text/event-stream")
            self.send_header("Cache-Control", "no-store")
            self.send_header("Connection", "close")
            self.end_headers()
            self.close_connection = True
            view.stream(self)
        else:
            self._send(b"not found\n", "text/plain", 404)
