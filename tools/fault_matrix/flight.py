"""One matrix flight with real processes: ``simbridge serve`` (the scenario's faults and
``--truth-out``), ``companion run`` (a flight log and ``--summary-json``), then, once the
vehicle has had ``settle_s`` to end what the companion left it doing, ``companion replay``."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

PYTHON = sys.executable
READY_TIMEOUT_S = 20.0  # serve's video server accepts connections within this
REPLAY_TIMEOUT_S = 120.0


class FlightError(RuntimeError):
    """A process of the flight could not be started or did not stop."""


@dataclass(frozen=True)
class FlightSetup:
    """What every flight of one matrix run shares."""

    folder: Path  # each flight gets a subfolder with its logs
    track: str = "mathworks_default"  # a built-in name or a track CSV
    seed: int = 1
    companion_max_time_s: float = 120.0  # companion run --max-time: it lands by itself then
    companion_timeout_s: float = 150.0  # the companion is killed after this (a hang)
    settle_s: float = 8.0  # how long serve runs on after the companion exits


@dataclass(frozen=True)
class FlightResult:
    """What one flight left: the truth, the companion's summary and exit code, the replay."""

    folder: Path
    truth: dict[str, Any]
    summary: dict[str, Any]
    exit_code: int | None  # None: killed after companion_timeout_s
    log_replays: bool | None  # None: no flight log


def free_port(kind: int) -> int:
    """A port nothing on 127.0.0.1 uses now (TCP or UDP)."""
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def fly(setup: FlightSetup, name: str, persona: str, serve_args: tuple[str, ...]
        ) -> FlightResult:
    """Fly one scenario; raises FlightError if serve does not start."""
    folder = setup.folder / f"{name.replace('/', '_')}-{persona}"
    folder.mkdir(parents=True, exist_ok=True)
    tcp = persona == "ardupilot"
    port = free_port(socket.SOCK_STREAM if tcp else socket.SOCK_DGRAM)
    video = free_port(socket.SOCK_STREAM)
    truth_path, summary_path = folder / "truth.json", folder / "summary.json"
    serve_cmd = [PYTHON, "-m", "simbridge", "serve", "--persona", persona, "--no-gcs",
                 "--mavlink", f"tcpin:127.0.0.1:{port}" if tcp else f"udpout:127.0.0.1:{port}",
                 "--video-port", str(video), "--track", setup.track, "--seed", str(setup.seed),
                 "--truth-out", str(truth_path), *serve_args]
    companion_cmd = [PYTHON, "-m", "companion", "run", "--connect",
                     f"tcp:127.0.0.1:{port}" if tcp else f"udpin:127.0.0.1:{port}",
                     "--log", str(folder / "flight"), "--summary-json", str(summary_path),
                     "--max-time", str(setup.companion_max_time_s)]
    with (folder / "serve.log").open("wb") as serve_log:
        serve = subprocess.Popen(serve_cmd, stdout=serve_log, stderr=subprocess.STDOUT)
        try:
            _wait_ready(serve, video, folder / "serve.log")
            exit_code = _run_companion(companion_cmd, folder, setup.companion_timeout_s)
            time.sleep(setup.settle_s)
        finally:
            _stop(serve)
    if not truth_path.exists():
        raise FlightError(f"simbridge serve wrote no truth: see {folder / 'serve.log'}")
    summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    log_dir = folder / "flight"
    replays = _replays(log_dir, folder) if (log_dir / "flight.mcap").exists() else None
    return FlightResult(folder, json.loads(truth_path.read_text()), summary, exit_code, replays)


def _wait_ready(serve: subprocess.Popen[bytes], video_port: int, log: Path) -> None:
    deadline = time.monotonic() + READY_TIMEOUT_S
    while time.monotonic() < deadline:
        if serve.poll() is not None:
            raise FlightError(f"simbridge serve exited with {serve.returncode}: see {log}")
        try:
            socket.create_connection(("127.0.0.1", video_port), timeout=0.2).close()
            return
        except OSError:
            time.sleep(0.1)
    raise FlightError(f"simbridge serve not up within {READY_TIMEOUT_S:.0f} s: see {log}")


def _run_companion(cmd: list[str], folder: Path, timeout_s: float) -> int | None:
    with (folder / "companion.log").open("wb") as out:
        proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT)
        try:
            return proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
            return None


def _stop(proc: subprocess.Popen[bytes], grace_s: float = 10.0) -> None:
    proc.terminate()
    try:
        proc.wait(timeout=grace_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        raise FlightError("simbridge serve did not stop on SIGTERM") from None


def _replays(log_dir: Path, folder: Path) -> bool:
    with (folder / "replay.log").open("wb") as out:
        done = subprocess.run([PYTHON, "-m", "companion", "replay", str(log_dir)], stdout=out,
                              stderr=subprocess.STDOUT, timeout=REPLAY_TIMEOUT_S, check=False)
    return done.returncode == 0
