"""Flight logs: what is written comes back exactly, standard tools open it, and a log cut short
(truncated file, SIGKILL of a real process) still reads and replays."""

from __future__ import annotations

import datetime
import logging
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink2

from companion.core.params import PRESETS, preset
from companion.core.pilot import Pilot
from companion.core.types import MissionState, Telemetry
from companion.flightlog import (
    FlightLogError,
    FlightRecorder,
    RecorderLogHandler,
    RecordingPilot,
    TlogWriter,
    WriterParams,
    default_log_dir,
    flight_info,
    prepare_log_dir,
    read_flight_log,
)
from companion.flightlog import schema as s
from companion.replay import replay

REPO = Path(__file__).resolve().parents[2]
W, H = 160, 120


def _frame(rng: np.random.Generator, col: int) -> np.ndarray:
    """Grey floor with camera noise and a vertical red line at ``col``."""
    f = rng.normal(128, 6, (H, W, 3)).clip(0, 255).astype(np.uint8)
    f[:, col - 8:col + 8] = (255, 0, 0)
    return f


def _fly_synthetic(path: Path, steps: int = 600, background: bool = False,
                   params: WriterParams | None = None) -> list[np.ndarray]:
    """Record a synthetic 3 s flight: a 5 Hz camera, a 200 Hz planner; returns the frames."""
    rng = np.random.default_rng(7)
    rec = FlightRecorder(path, background=background, params=params)
    rec.metadata(s.META_FLIGHT, flight_info("test", "simulated", "none: test"))
    pilot = RecordingPilot(Pilot(preset("paper"), W, H), rec, preset("paper"), W, H,
                           frame_time="capture", time_ns=lambda t: round(t * 1e9))
    frames = []
    for k in range(steps):
        t = k * 0.005
        if k % 40 == 0:
            frames.append(_frame(rng, 80 + k // 40))
            pilot.on_frame(t, frames[-1])
        height = min(1.1, 0.4 * t)
        pilot.step(t, Telemetry((0.001 * k, 0.0, -height), (0.2, 0.0, -0.4), 0.0, height < 0.05))
    rec.close({"code": 0})
    return frames


def test_frames_telemetry_and_decisions_read_back_exactly(tmp_path: Path) -> None:
    path = tmp_path / "flight.mcap"
    frames = _fly_synthetic(path)
    log = read_flight_log(tmp_path)  # the folder works as well as the file
    assert log.truncated is None
    assert [np.array_equal(a, b.rgb()) for a, b in zip(frames, log.frames, strict=True)] == [
        True] * len(frames)  # lossless, noise included
    assert len(log.steps) == 600 and log.steps[0].telemetry.position_ned_m == (0.0, 0.0, -0.0)
    assert log.params == preset("paper") and (log.width_px, log.height_px) == (W, H)
    assert log.outcome == {"code": 0}
    assert replay(log).identical


def test_the_file_is_standard_mcap_with_foxglove_image_schema(tmp_path: Path) -> None:
    _fly_synthetic(tmp_path / "f.mcap")
    with (tmp_path / "f.mcap").open("rb") as f:
        reader = make_reader(f)  # the indexed reader viewers use: summary and indexes present
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        schemas = {ch.topic: summary.schemas[ch.schema_id].name
                   for ch in summary.channels.values()}
        assert schemas[s.TOPIC_IMAGE] == "foxglove.CompressedImage"
        assert schemas[s.TOPIC_LOG] == "foxglove.Log"
        assert summary.statistics.chunk_count >= 3  # one chunk per second of flight
        names = {m.name for m in reader.iter_metadata()}
        assert {s.META_FLIGHT, s.META_PILOT, s.META_OUTCOME} <= names


def test_a_log_cut_anywhere_reads_a_replayable_prefix(tmp_path: Path) -> None:
    full = tmp_path / "full.mcap"
    _fly_synthetic(full, params=WriterParams(chunk_period_s=0.25))
    data = full.read_bytes()
    whole = read_flight_log(full)
    cut = tmp_path / "cut.mcap"
    lengths = []
    for size in (len(data) // 5, len(data) // 2, len(data) - 10):
        cut.write_bytes(data[:size])
        log = read_flight_log(cut)
        assert log.truncated and "ends mid-record" in log.truncated
        assert log.calls == whole.calls[:len(log.calls)]  # a prefix, in order
        assert replay(log).identical
        lengths.append(len(log.calls))
    assert 0 < lengths[0] < lengths[1] <= lengths[2] <= len(whole.calls)


def test_missing_foreign_and_damaged_files_say_what_is_wrong(tmp_path: Path) -> None:
    with pytest.raises(FlightLogError, match="no flight log at"):
        read_flight_log(tmp_path / "nope")
    (tmp_path / "junk.mcap").write_bytes(b"not an mcap at all" * 10)
    with pytest.raises(FlightLogError, match="not an MCAP file"):
        read_flight_log(tmp_path / "junk.mcap")
    path = tmp_path / "f.mcap"
    _fly_synthetic(path)
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF  # one flipped byte inside a chunk
    (tmp_path / "bad.mcap").write_bytes(bytes(data))
    with pytest.raises(FlightLogError, match="damaged"):
        read_flight_log(tmp_path / "bad.mcap")


def test_log_folders_are_dated_unique_and_never_overwritten(tmp_path: Path) -> None:
    now = datetime.datetime(2026, 5, 4, 13, 2, 1)
    first = default_log_dir(now, parent=tmp_path)
    assert first.name == "flight-20260504-130201"
    first.mkdir()
    assert default_log_dir(now, parent=tmp_path).name == "flight-20260504-130201-2"
    assert re.fullmatch(r"flight-\d{8}-\d{6}", default_log_dir().name)
    folder = prepare_log_dir(tmp_path / "log")
    _fly_synthetic(folder / "flight.mcap")
    with pytest.raises(FlightLogError, match="already holds a flight log"):
        prepare_log_dir(folder)
    with pytest.raises(FlightLogError, match="exists already"):
        FlightRecorder(folder / "flight.mcap", background=False)


def test_background_recorder_keeps_call_order_and_log_lines(tmp_path: Path) -> None:
    path = tmp_path / "bg.mcap"
    logger = logging.getLogger("companion.test_flightlog")
    rec = FlightRecorder(path, background=True)
    handler = RecorderLogHandler(rec)
    logger.addHandler(handler)
    try:
        rec.metadata(s.META_FLIGHT, flight_info("test", "wall", "none"))
        pilot = RecordingPilot(Pilot(preset("redline"), W, H), rec, preset("redline"), W, H)
        rng = np.random.default_rng(1)
        for k in range(400):
            if k % 40 == 0:
                pilot.on_frame(k * 0.005, _frame(rng, 80))
            pilot.step(k * 0.005, Telemetry((0.0, 0.0, -1.1), (0.0, 0.0, 0.0), 0.0, False))
        logger.warning("line lost for %.1f s", 1.5)
    finally:
        logger.removeHandler(handler)
        rec.close({"code": 0})
    log = read_flight_log(path)
    assert [c.call for c in log.calls] == list(range(410))
    assert any(line.message == "line lost for 1.5 s" and line.level == 3 for line in log.logs)
    assert replay(log).identical


def test_tlog_opens_in_pymavlink_with_every_packet(tmp_path: Path) -> None:
    tlog = TlogWriter(tmp_path / "mavlink.tlog")
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=191)
    sent = [mav.heartbeat_encode(18, 8, 0, 0, 4), mav.set_position_target_local_ned_encode(
        0, 1, 1, 1, 0x09F8, 1.0, 2.0, -1.1, 0, 0, 0, 0, 0, 0, 0.0, 0)]
    for _ in range(3):
        for m in sent:
            tlog.write_packet(m.pack(mav))
    tlog.close()
    conn = mavutil.mavlink_connection(str(tmp_path / "mavlink.tlog"))
    got = []
    while (m := conn.recv_match()) is not None:
        got.append((m.get_type(), m._timestamp))
    assert [g[0] for g in got] == ["HEARTBEAT", "SET_POSITION_TARGET_LOCAL_NED"] * 3
    assert all(abs(ts - time.time()) < 60 for _, ts in got)  # Unix time stamps


def test_telemetry_of_logs_before_attitude_was_recorded_reads_as_level() -> None:
    tel = Telemetry((1.0, 2.0, -1.1), (0.1, 0.0, 0.0), 0.5, False, 0.05, -0.02)
    assert s.telemetry_from_json(s.telemetry_to_json(tel)) == tel
    old = {k: v for k, v in s.telemetry_to_json(tel).items() if k not in ("roll_rad", "pitch_rad")}
    assert s.telemetry_from_json(old) == Telemetry((1.0, 2.0, -1.1), (0.1, 0.0, 0.0), 0.5, False)


def test_parameters_of_every_preset_survive_json(tmp_path: Path) -> None:
    for params in PRESETS.values():
        assert s.params_from_json(s.normalised(s.params_to_json(params))) == params


@pytest.mark.realtime
def test_sigkill_of_a_recording_simbridge_fly_leaves_a_replayable_log(tmp_path: Path) -> None:
    """A real process killed mid-flight: what it wrote reads and replays bit for bit."""
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    log_dir = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "simbridge", "fly", "--log", str(log_dir)],
                            cwd=tmp_path, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    mcap = log_dir / "flight.mcap"
    try:
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and proc.poll() is None:
            if mcap.exists() and mcap.stat().st_size > 150_000:  # a few seconds of flight
                os.kill(proc.pid, signal.SIGKILL)
                break
            time.sleep(0.002)
    finally:
        proc.kill()
        proc.wait()
    assert proc.returncode == -signal.SIGKILL, "the flight ended before it could be killed"
    log = read_flight_log(log_dir)
    assert log.truncated is not None and log.outcome is None  # no summary: it never closed
    assert log.duration_s > 2.0 and len(log.steps) > 400
    assert log.steps[-1].decision.state is not MissionState.LANDED  # killed in the air
    assert replay(log).identical


def test_simbridge_fly_logs_by_default_and_not_with_no_log(tmp_path: Path,
                                                           monkeypatch: pytest.MonkeyPatch) -> None:
    from simbridge.cli.main import main

    (tmp_path / "t.csv").write_text("strip_start,0.02,0,0.1\nstrip_end,0.5,0,0.1\n"
                                    "marker,0.65,0,0.2\n")
    monkeypatch.chdir(tmp_path)
    assert main(["fly", "--track", "t.csv", "--no-log", "--json"]) == 0
    assert not list(tmp_path.glob("flight-*"))
    assert main(["fly", "--track", "t.csv", "--json"]) == 0
    (folder,) = tmp_path.glob("flight-*")
    log = read_flight_log(folder)
    assert log.flight["source"] == "simbridge fly" and "no MAVLink" in log.flight["tlog"]
    assert log.track_csv is not None and "marker" in log.track_csv
    assert log.outcome is not None and log.outcome["success"] is True
    assert not (folder / "mavlink.tlog").exists()


def test_every_message_field_is_documented_in_its_schema(tmp_path: Path) -> None:
    from companion.flightlog.reader import iter_records

    _fly_synthetic(tmp_path / "f.mcap")
    seen = set()
    for topic, msg in iter_records(tmp_path / "f.mcap"):
        if topic in s.SCHEMAS:
            props = s.SCHEMAS[topic]["properties"]
            assert set(msg) <= set(props), (topic, set(msg) - set(props))
            if topic == s.TOPIC_STEP:
                assert set(msg["decision"]) == set(props["decision"]["properties"])
            seen.add(topic)
    assert seen == {s.TOPIC_IMAGE, s.TOPIC_IPS, s.TOPIC_STEP}


def test_a_frame_the_ips_rejects_is_recorded_and_replayed(tmp_path: Path) -> None:
    from companion.core.ips import FrameError

    rec = FlightRecorder(tmp_path / "f.mcap", background=False)
    rec.metadata(s.META_FLIGHT, flight_info("test", "simulated", "none"))
    pilot = RecordingPilot(Pilot(preset("paper"), W, H), rec, preset("paper"), W, H)
    with pytest.raises(FrameError):
        pilot.on_frame(0.0, np.zeros((H // 2, W // 2, 3), np.uint8))  # a camera of another size
    pilot.on_frame(0.2, _frame(np.random.default_rng(0), 80))
    pilot.step(0.2, Telemetry((0.0, 0.0, -1.1), (0.0, 0.0, 0.0), 0.0, False))
    rec.close()
    log = read_flight_log(tmp_path / "f.mcap")
    assert "80x60" in str(log.ips[0]["error"]) and log.ips[1]["error"] is None
    assert replay(log).identical
