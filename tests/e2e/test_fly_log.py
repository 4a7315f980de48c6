"""A real flight over MAVLink leaves a flight log that standard tools open and that replays
bit for bit; a changed parameter diverges; a companion killed mid-flight leaves a log that
still replays (simbridge serve + companion run, separate processes, real sockets)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from pymavlink import mavutil

from companion.flightlog import read_flight_log
from tests.support.flights import Processes, assert_landed_on_marker
from tests.support.processes import PYTHON, REPO, wait_for_line

IN_OFFBOARD = "phase PRESTREAM -> OFFBOARD"


def _replay(log_dir: Path, *args: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.run([PYTHON, "-m", "companion.cli", "replay", str(log_dir), *args],
                          capture_output=True, text=True, timeout=60, env=env)


def _tlog_types(path: Path) -> dict[str, int]:
    conn = mavutil.mavlink_connection(str(path))
    counts: dict[str, int] = {}
    while (msg := conn.recv_match()) is not None:
        counts[msg.get_type()] = counts.get(msg.get_type(), 0) + 1
    conn.close()
    return counts


@pytest.mark.realtime
def test_mavlink_flight_log_opens_in_standard_tools_and_replays(procs: Processes) -> None:
    sim = procs.start_sim(procs.track(), "px4")
    run = procs.run_companion("--connect", sim.connect, "--max-time", "60")  # default folder
    assert_landed_on_marker(run, sim)
    (folder,) = procs.tmp.glob("flight-*")  # flight-YYYYmmdd-HHMMSS in the working directory
    assert run.summary["log_dir"].endswith(folder.name)

    log = read_flight_log(folder)
    assert log.truncated is None and log.outcome is not None and log.outcome["code"] == 0
    assert log.flight["source"] == "companion run" and log.flight["tlog"] == "mavlink.tlog"
    assert len(log.frames) >= 20 and log.frames[0].capture_s is None  # MJPEG: arrival only
    assert any(IN_OFFBOARD in line.message for line in log.logs)  # the companion's log lines

    types = _tlog_types(folder / "mavlink.tlog")  # both directions of the link
    assert types.get("SET_POSITION_TARGET_LOCAL_NED", 0) > 100  # sent
    assert types.get("LOCAL_POSITION_NED", 0) > 100 and types.get("COMMAND_ACK", 0) >= 2
    dump = subprocess.run([PYTHON, str(Path(sys.executable).parent / "mavlogdump.py"),
                           "--types", "HEARTBEAT", str(folder / "mavlink.tlog")],
                          capture_output=True, text=True, timeout=60)
    assert dump.returncode == 0 and dump.stdout.count("HEARTBEAT {") > 5

    same = _replay(folder)
    assert same.returncode == 0, same.stdout + same.stderr
    assert "IDENTICAL" in same.stdout
    changed = _replay(folder, "--set", "ips.erosion_px=18")  # wider than the line: it vanishes
    assert changed.returncode == 1, changed.stdout + changed.stderr
    assert "DIVERGED at t=" in changed.stdout and ": ips." in changed.stdout
    assert "parameter ips.erosion_px: recorded 8, replayed 18" in changed.stdout
    assert "first state change" in changed.stdout


@pytest.mark.realtime
def test_sigkill_mid_flight_leaves_a_replayable_log(procs: Processes) -> None:
    sim = procs.start_sim(procs.track(), "px4")
    folder = procs.tmp / "killed"
    proc, _out, err, _summary = procs.start_companion("--connect", sim.connect, "--log",
                                                      str(folder))
    wait_for_line(err, IN_OFFBOARD, proc)
    time.sleep(2.0)  # following the line
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)
    assert proc.returncode == -signal.SIGKILL

    log = read_flight_log(folder)
    assert log.truncated is not None and log.outcome is None  # it never closed the file
    states = {c.decision.state.name for c in log.steps}
    assert "FOLLOWING" in states and "LANDED" not in states
    assert log.duration_s > 3.0
    replayed = _replay(folder)
    assert replayed.returncode == 0, replayed.stdout + replayed.stderr
    assert "cut short" in replayed.stdout and "IDENTICAL" in replayed.stdout
    assert _tlog_types(folder / "mavlink.tlog").get("SET_POSITION_TARGET_LOCAL_NED", 0) > 50
