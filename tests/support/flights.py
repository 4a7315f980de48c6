"""End-to-end flights: ``simbridge serve`` and ``companion run`` as separate processes over real
sockets on 127.0.0.1, each test on its own free ports, and what a landed flight must show."""

from __future__ import annotations

import json
import socket
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

from tests.support.ports import free_port
from tests.support.processes import PYTHON, Children, tail
from tests.support.tracks import SHORT_TRACK_CSV, SHORT_TRACK_MARKER_NE

MARKER_RADIUS_M = 0.10  # landed on the marker: the touch-down is within its disc


@dataclass
class Sim:
    """A running ``simbridge serve``."""

    proc: subprocess.Popen[bytes]
    persona: str
    mavlink_port: int
    video_port: int
    log_path: Path

    @property
    def connect(self) -> str:
        """The companion's ``--connect`` for this vehicle."""
        if self.persona == "ardupilot":
            return f"tcp:127.0.0.1:{self.mavlink_port}"
        return f"udpin:127.0.0.1:{self.mavlink_port}"

    @property
    def video_url(self) -> str:
        return f"http://127.0.0.1:{self.video_port}/stream.mjpg"

    def log(self) -> str:
        return tail(self.log_path)


@dataclass
class Run:
    """A finished ``companion run``."""

    returncode: int
    stdout: str
    stderr_path: Path
    summary: dict[str, Any] = field(default_factory=dict)

    def log(self) -> str:
        return tail(self.stderr_path)


class Processes:
    """The simulator and companion processes of one test (the companion is stopped first)."""

    def __init__(self, tmp_path: Path) -> None:
        self.tmp = tmp_path
        self.children = Children(tmp_path)

    def track(self, csv_text: str = SHORT_TRACK_CSV, name: str = "short") -> Path:
        path = self.tmp / f"{name}.csv"
        path.write_text(csv_text)
        return path

    def start_sim(self, track: Path, persona: str = "px4", *extra: str,
                  ready_timeout_s: float = 15.0) -> Sim:
        kind = socket.SOCK_STREAM if persona == "ardupilot" else socket.SOCK_DGRAM
        port, video = free_port(kind), free_port()
        conn = (f"tcpin:127.0.0.1:{port}" if persona == "ardupilot"
                else f"udpout:127.0.0.1:{port}")
        log_path = self.tmp / f"simbridge-{persona}.log"
        proc = self.children.start(
            [PYTHON, "-m", "simbridge", "serve", "--persona", persona, "--mavlink", conn,
             "--no-gcs", "--video-port", str(video), "--track", str(track), *extra], log_path)
        sim = Sim(proc, persona, port, video, log_path)
        deadline = time.monotonic() + ready_timeout_s
        while time.monotonic() < deadline:  # up once its video server accepts connections
            if proc.poll() is not None:
                pytest.fail(f"simbridge serve exited with {proc.returncode}:\n{sim.log()}")
            try:
                socket.create_connection(("127.0.0.1", video), timeout=0.2).close()
                return sim
            except OSError:
                time.sleep(0.1)
        pytest.fail(f"simbridge serve not up within {ready_timeout_s} s:\n{sim.log()}")

    def start_companion(self, *args: str, name: str = "companion") -> tuple[
            subprocess.Popen[bytes], Path, Path, Path]:
        """``companion run ARGS`` in the background: (process, stdout, stderr, summary json)."""
        out, err, summary = (self.tmp / f"{name}.out", self.tmp / f"{name}.err",
                             self.tmp / f"{name}.json")
        proc = self.children.start(
            [PYTHON, "-m", "companion.cli", "run", *args, "--summary-json", str(summary)],
            out, stderr=err, stop_first=True)
        return proc, out, err, summary

    def run_companion(self, *args: str, timeout_s: float = 60.0,
                      name: str = "companion") -> Run:
        proc, out, err, summary = self.start_companion(*args, name=name)
        return self.finish(proc, out, err, summary, timeout_s)

    def finish(self, proc: subprocess.Popen[bytes], out: Path, err: Path, summary: Path,
               timeout_s: float) -> Run:
        try:
            proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
            pytest.fail(f"companion run did not finish in {timeout_s} s:\n{tail(err)}")
        data = json.loads(summary.read_text()) if summary.exists() else {}
        return Run(proc.returncode, out.read_text(), err, data)


def assert_landed_on_marker(run: Run, sim: Sim) -> None:
    """Exit 0, a summary line, and a touch-down on the marker disc."""
    logs = f"\ncompanion:\n{run.log()}\nsimbridge:\n{sim.log()}"
    assert run.returncode == 0, f"exit {run.returncode}: {run.stdout}{logs}"
    assert "companion: OK (exit 0): landed on the marker" in run.stdout
    n, e = run.summary["touchdown_ne_m"]
    miss = ((n - SHORT_TRACK_MARKER_NE[0]) ** 2 + (e - SHORT_TRACK_MARKER_NE[1]) ** 2) ** 0.5
    assert miss < MARKER_RADIUS_M, f"touched down {miss:.3f} m from the marker centre{logs}"
    stream = run.summary["stream"]
    assert stream["setpoint_interval_mean_s"] <= 1 / 20, "setpoint stream below 20 Hz"
