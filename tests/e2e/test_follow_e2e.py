"""Three processes: a vehicle with its camera off (``simbridge serve --no-video``), the camera
bridge following it on a second MAVLink link (``python -m simbridge camera``, i.e.
``simbridge camera --follow``), and ``companion run`` flying it with the bridge's frames.

The vehicle stands in for ArduPilot SITL (two TCP serial ports, like 5760 and 5762) or PX4 SITL
(an offboard UDP link and a second UDP link). ``simbridge serve`` does not forward MAVLink
between its links (ArduPilot and PX4 do), so the companion is given the bridge's stream URL
rather than discovering the camera through the vehicle.
"""

from __future__ import annotations

import re
import socket
import subprocess
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from tests.support.flights import MARKER_RADIUS_M, Processes, Sim, assert_landed_on_marker
from tests.support.ports import free_port
from tests.support.processes import PYTHON, wait_for_line

FRAMES_STOPPED = 10  # companion.runtime.outcome.ExitCode: the camera stopped, held, then landed
IN_OFFBOARD = "phase PRESTREAM -> OFFBOARD"


@dataclass
class Bridge:
    """A running camera bridge."""

    proc: subprocess.Popen[bytes]
    video_port: int
    log_path: Path

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.video_port}/stream.mjpg"

    def log(self) -> str:
        return self.log_path.read_text(errors="replace") if self.log_path.exists() else ""


def start_vehicle(procs: Processes, track: Path, persona: str, onboard: str,
                  second: tuple[str, str]) -> Sim:
    """``simbridge serve --no-video`` with an onboard link and a second one (option, conn)."""
    log_path = procs.tmp / f"vehicle-{persona}.log"
    proc = procs.children.start(
        [PYTHON, "-m", "simbridge", "serve", "--persona", persona, "--no-video", "--no-gcs",
         "--track", str(track), "--mavlink", onboard, *second], log_path)
    wait_for_line(log_path, f"simbridge {persona} vehicle on track", proc, timeout_s=15)
    return Sim(proc, persona, int(onboard.rsplit(":", 1)[1]), 0, log_path)


def start_bridge(procs: Processes, follow: str, track: Path) -> Bridge:
    """The camera bridge on ``follow``; returns once it serves frames."""
    video = free_port()
    log_path = procs.tmp / "bridge.log"
    proc = procs.children.start(  # stopped after the companion, before the vehicle
        [PYTHON, "-m", "simbridge", "camera", "--follow", follow, "--track", str(track),
         "--video-port", str(video), "--connect-timeout", "15"], log_path, stop_first=True)
    wait_for_line(log_path, "serving frames (pose from", proc, timeout_s=20)
    return Bridge(proc, video, log_path)


def mjpeg_parts(port: int, seconds: float) -> int:
    """How many JPEG parts /stream.mjpg delivers in ``seconds`` (the first is the latest frame
    the server already had)."""
    buf = b""
    with socket.create_connection(("127.0.0.1", port), timeout=0.2) as s:
        s.sendall(b"GET /stream.mjpg HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n")
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            try:
                chunk = s.recv(65536)
            except TimeoutError:
                continue
            if not chunk:
                break
            buf += chunk
    return buf.count(b"--frame\r\n")


def _logs(run_log: str, sim: Sim, bridge: Bridge) -> str:
    tail = "\n".join(bridge.log().splitlines()[-25:])
    return f"\ncompanion:\n{run_log}\nvehicle:\n{sim.log()}\nbridge:\n{tail}"


@pytest.mark.realtime
def test_companion_flies_an_ardupilot_vehicle_with_the_bridge_camera(procs: Processes) -> None:
    track = procs.track()
    p0, p1 = free_port(), free_port()  # ArduPilot SITL: SERIAL0 5760, SERIAL1 5762
    sim = start_vehicle(procs, track, "ardupilot", f"tcpin:127.0.0.1:{p0}",
                        ("--mavlink", f"tcpin:127.0.0.1:{p1}"))
    bridge = start_bridge(procs, f"tcp:127.0.0.1:{p1}", track)
    assert mjpeg_parts(bridge.video_port, 1.5) >= 6, bridge.log()  # 5 Hz, fresh
    sim.video_port = bridge.video_port
    # No --camera: the companion discovers the bridge's camera through the vehicle, which
    # forwards between its links as ArduPilot does.
    run = procs.run_companion("--connect", sim.connect, "--max-time", "60")
    assert_landed_on_marker(run, sim)
    assert "connected to ArduPilot" in run.log(), _logs(run.log(), sim, bridge)
    log = bridge.log()
    assert "following the ArduPilot vehicle 1/1" in log
    # the persona offers its truth as ArduPilot SITL does: frames are rendered from it
    assert "rendering from the simulator's ground truth (SIM_STATE)" in log
    assert "serving frames (pose from SIM_STATE + SIM_STATE)" in log
    landed = re.search(r"touch-down \(pose from SIM_STATE\): ([\d.]+) cm from the marker", log)
    assert landed is not None and float(landed.group(1)) < 100 * MARKER_RADIUS_M, (
        "the bridge did not judge the touch-down on the truth" + _logs(run.log(), sim, bridge))
    assert "not serving frames" not in log.split("serving frames (pose from")[1], (
        "frames were withheld during the flight" + _logs(run.log(), sim, bridge))


class UdpRelay:
    """Relays UDP between the vehicle's second link and the bridge until frozen."""

    def __init__(self, bridge_port: int) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.1)
        self.port = int(self.sock.getsockname()[1])
        self.bridge = ("127.0.0.1", bridge_port)
        self.flowing = threading.Event()
        self.flowing.set()
        self.stopping = threading.Event()
        self._vehicle: tuple[str, int] | None = None
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self.stopping.is_set():
            try:
                data, addr = self.sock.recvfrom(65536)
            except TimeoutError:
                continue
            if not self.flowing.is_set():
                continue  # frozen: the telemetry (and everything else) vanishes
            if addr == self.bridge:
                if self._vehicle is not None:
                    self.sock.sendto(data, self._vehicle)
            else:
                self._vehicle = addr
                self.sock.sendto(data, self.bridge)

    def close(self) -> None:
        self.stopping.set()
        self._thread.join(timeout=2)
        self.sock.close()


@pytest.fixture
def relay_box() -> Iterator[list[UdpRelay]]:
    relays: list[UdpRelay] = []
    yield relays
    for r in relays:
        r.close()


@pytest.mark.realtime
def test_frozen_telemetry_stops_fresh_frames_and_the_companion_holds_then_lands(
        procs: Processes, relay_box: list[UdpRelay]) -> None:
    track = procs.track()
    bridge_port = free_port(socket.SOCK_DGRAM)
    relay = UdpRelay(bridge_port)
    relay_box.append(relay)
    p0 = free_port(socket.SOCK_DGRAM)  # PX4 SITL: offboard link 14540, a second link 14550
    sim = start_vehicle(procs, track, "px4", f"udpout:127.0.0.1:{p0}",
                        ("--gcs", f"udpout:127.0.0.1:{relay.port}"))
    bridge = start_bridge(procs, f"udpin:127.0.0.1:{bridge_port}", track)
    assert "following the PX4 vehicle 1/1" in bridge.log()
    assert "serving frames (pose from HIL_STATE_QUATERNION + HIL_STATE_QUATERNION)" in (
        bridge.log())  # PX4 SIH's truth, as the PX4 persona offers it
    proc, out, err, summary = procs.start_companion("--connect", sim.connect,
                                                    "--camera", bridge.url)
    wait_for_line(err, IN_OFFBOARD, proc)
    relay.flowing.clear()  # telemetry freezes mid-flight
    wait_for_line(bridge.log_path, "not serving frames: telemetry stale", bridge.proc,
                  timeout_s=3)
    assert mjpeg_parts(bridge.video_port, 1.5) == 1, "still serving fresh frames"
    run = procs.finish(proc, out, err, summary, timeout_s=30)
    logs = _logs(run.log(), sim, bridge)
    assert run.returncode == FRAMES_STOPPED, f"{run.stdout}{logs}"
    assert "camera frames stopped; landing after the hold" in run.stdout, logs
    assert run.summary.get("touchdown_ne_m") is not None, "the companion must land" + logs
    assert "no HEARTBEAT from the vehicle" in bridge.log()
