"""The vehicle side of the MAVLink fuzz targets: a relay on 127.0.0.1 between a real
``python -m simbridge serve`` process and a companion link, watching what both send.

``serve --mavlink udpout:127.0.0.1:RELAY`` sends to the relay, which forwards to the
companion's ``udpin`` port and back. Fuzz enters from the relay's own socket, so it comes from
the address the companion hears its vehicle on (and the address ``serve`` answers). The relay
parses both directions: every SET_POSITION_TARGET_LOCAL_NED the companion sends (all must be
finite), the vehicle's heartbeats (the longest gap), and its position, attitude and position
target (all must be finite).
"""

from __future__ import annotations

import math
import socket
import subprocess
import sys
import threading
import time
from collections import Counter
from pathlib import Path
from typing import Any

from pymavlink.dialects.v20 import all as mav

from .counts import reason

VEHICLE = (1, 1)  # simbridge's autopilot: sysid 1, compid 1
_CHECKED = {  # the vehicle's messages whose values must be finite: their fields
    "LOCAL_POSITION_NED": ("x", "y", "z", "vx", "vy", "vz"),
    "ATTITUDE": ("roll", "pitch", "yaw"),
    "POSITION_TARGET_LOCAL_NED": ("x", "y", "z"),
}
_SETPOINT = ("x", "y", "z", "yaw")


class Relay:
    """Forwards datagrams between ``serve`` and the companion's udpin port; counts what it sees."""

    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.port: int = self.sock.getsockname()[1]
        self.companion_addr: tuple[str, int] | None = None
        self.serve_addr: tuple[str, int] | None = None
        self.seen: Counter[str] = Counter()
        self.non_finite: Counter[str] = Counter()
        self.heartbeat_s: float | None = None
        self.max_heartbeat_gap_s = 0.0
        self.watch_gaps = False
        self._companion_parser = _parser()
        self._vehicle_parser = _parser()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="fuzz-relay", daemon=True)

    def start(self, companion_port: int) -> None:
        self.companion_addr = ("127.0.0.1", companion_port)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.sock.close()

    def to_companion(self, data: bytes) -> None:
        assert self.companion_addr is not None
        self.sock.sendto(data, self.companion_addr)

    def to_serve(self, data: bytes) -> None:
        assert self.serve_addr is not None, "serve has sent nothing yet"
        self.sock.sendto(data, self.serve_addr)

    def _loop(self) -> None:
        while not self._stop.is_set():
            try:
                data, addr = self.sock.recvfrom(65536)
            except TimeoutError:
                continue
            except OSError:
                return
            if addr == self.companion_addr:
                self._from_companion(data)
                if self.serve_addr is not None:
                    self.sock.sendto(data, self.serve_addr)
            else:
                self.serve_addr = self.serve_addr or addr
                self._from_vehicle(data)
                assert self.companion_addr is not None
                self.sock.sendto(data, self.companion_addr)

    def _from_companion(self, data: bytes) -> None:
        for msg in _parse(self._companion_parser, data):
            if msg.get_type() == "SET_POSITION_TARGET_LOCAL_NED":
                self.seen["SET_POSITION_TARGET_LOCAL_NED sent by the companion"] += 1
                if not all(math.isfinite(getattr(msg, f)) for f in _SETPOINT):
                    self.non_finite["setpoints sent by the companion"] += 1

    def _from_vehicle(self, data: bytes) -> None:
        for msg in _parse(self._vehicle_parser, data):
            kind = msg.get_type()
            if (msg.get_srcSystem(), msg.get_srcComponent()) != VEHICLE:
                continue
            if kind == "HEARTBEAT":
                now = time.monotonic()
                if self.heartbeat_s is not None and self.watch_gaps:
                    self.max_heartbeat_gap_s = max(self.max_heartbeat_gap_s,
                                                   now - self.heartbeat_s)
                self.heartbeat_s = now
                self.seen["HEARTBEAT from the vehicle"] += 1
            fields = _CHECKED.get(kind)
            if fields is not None:
                self.seen[f"{kind} from the vehicle"] += 1
                if not all(math.isfinite(getattr(msg, f)) for f in fields):
                    self.non_finite[f"{kind} from the vehicle"] += 1


def _parser() -> Any:
    parser = mav.MAVLink(None)
    parser.robust_parsing = True
    return parser


def _parse(parser: Any, data: bytes) -> list[Any]:
    try:
        return [m for m in parser.parse_buffer(data) or [] if m.get_type() != "BAD_DATA"]
    except Exception:  # the relay watches; a message it cannot decode is not its business
        return []


class ServeProcess:
    """``python -m simbridge serve`` on ``track`` sending to ``relay_port``, logging to
    ``log``; with ``video``, its camera and MJPEG stream on a free port, else none."""

    def __init__(self, relay_port: int, log: Path, seed: int, video: bool = False,
                 track: str = "mathworks_default") -> None:
        self.log = log
        with log.open("wb") as out:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "simbridge", "serve", "--mavlink",
                 f"udpout:127.0.0.1:{relay_port}", "--no-gcs", "--seed", str(seed),
                 "--track", track, *(["--video-port", "0"] if video else ["--no-video"])],
                stdout=out, stderr=subprocess.STDOUT)

    @property
    def alive(self) -> bool:
        return self.proc.poll() is None

    def stop(self) -> int:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        return self.proc.returncode

    def log_lines(self) -> Counter[str]:
        """Its WARNING, ERROR (marked so) and traceback lines, as tally keys."""
        tally: Counter[str] = Counter()
        for line in self.log.read_text(errors="replace").splitlines():
            if line.startswith("Traceback"):
                tally["Traceback"] += 1
            elif " ERROR " in line or " CRITICAL " in line:
                tally["ERROR " + reason(line.split(": ", 1)[-1], 70)] += 1
            elif " WARNING " in line:
                tally[reason(line.split(": ", 1)[-1], 70)] += 1
        return tally
