"""redline-flight-metrics: a recorded flight's metrics, the same as the simulator measured."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest

from companion.flightlog import read_flight_log
from redline_tools.flight_metrics import main

DATA = Path(__file__).resolve().parents[1] / "data"
RECORDINGS = ("straight", "corner", "degraded", "no_marker")


def test_prints_the_metrics_table(capsys: pytest.CaptureFixture[str]) -> None:
    log = DATA / "straight.mcap"
    assert main([str(log)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == f"flight log {log} (simbridge fly)"
    assert "  success                         True" in lines
    frames = len(read_flight_log(log).frames)
    assert f"  frames                          {frames}" in lines
    assert any(line.startswith("  landing_error_m ") for line in lines)


@pytest.mark.parametrize("name", RECORDINGS)
def test_json_agrees_with_the_outcome_the_simulator_recorded(
    name: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main([str(DATA / f"{name}.mcap"), "--json"]) == 0
    m = json.loads(capsys.readouterr().out)
    recorded = m["outcome"]
    assert m["track"] == recorded["track"] == name
    for key in ("success", "failure", "frames"):
        assert m[key] == recorded[key], key
    for key in ("landing_error_m", "path_error_mean_m", "path_error_max_m"):
        assert m[key] == pytest.approx(recorded[key], abs=1e-3), key
    # the log has the vehicle at each planner step only: the touch-down within one period
    period_s = read_flight_log(DATA / f"{name}.mcap").params.planner.period_s
    assert m["mission_time_s"] == pytest.approx(recorded["mission_time_s"], abs=period_s + 1e-9)


def _json(argv: list[str], capsys: pytest.CaptureFixture[str]) -> dict[str, Any]:
    assert main([*argv, "--json"]) == 0
    out: dict[str, Any] = json.loads(capsys.readouterr().out)
    return out


def test_track_offset_and_yaw_place_the_track(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = str(DATA / "straight.mcap")
    csv = tmp_path / "straight.csv"  # the logged track: marker 1.15 m north of the origin
    csv.write_text(read_flight_log(log).track_csv or "")
    logged = _json([log], capsys)
    same = _json([log, "--track", str(csv)], capsys)
    assert same["landing_error_m"] == logged["landing_error_m"]
    n, e = logged["touchdown_ne_m"]
    east = _json([log, "--track", str(csv), "--offset", "0,0.3"], capsys)
    assert east["landing_error_m"] == pytest.approx(math.hypot(n - 1.15, e - 0.3), abs=1e-4)
    turned = _json([log, "--track", str(csv), "--yaw", "90"], capsys)  # north turns east
    assert turned["landing_error_m"] == pytest.approx(math.hypot(n, e - 1.15), abs=1e-4)
    other = _json([log, "--track", "mathworks_default"], capsys)
    assert other["track"] == "mathworks_default"


def test_a_missing_log_is_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main([str(tmp_path / "nothing")]) == 2
    assert capsys.readouterr().err.startswith("redline-flight-metrics: error: no flight log")


def test_an_unknown_track_is_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert main([str(DATA / "straight.mcap"), "--track", "no_such_track"]) == 2
    assert capsys.readouterr().err.startswith(
        "redline-flight-metrics: error: 'no_such_track' is neither a built-in track")
