"""redline-make-test-recordings: remakes a test recording that reads back as a flight log."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from companion.flightlog import read_flight_log
from redline_tools.make_test_recordings import main

DATA = Path(__file__).resolve().parents[1] / "data"


def test_remakes_the_straight_recording(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--out", str(tmp_path), "--only", "straight"]) == 0
    out, err = capsys.readouterr()
    assert out.startswith("straight ") and out.endswith("  landed on the marker\n")
    assert err == f"{(tmp_path / 'straight.mcap').stat().st_size / 1e6:.2f} MB in {tmp_path}\n"
    assert [p.name for p in tmp_path.iterdir()] == ["straight.mcap"]
    made, committed = read_flight_log(tmp_path / "straight.mcap"), read_flight_log(
        DATA / "straight.mcap")
    assert made.truncated is None
    assert len(made.frames) == len(committed.frames) > 0
    assert made.track_csv == committed.track_csv
    assert json.loads(made.flight["argv"]) == ["redline-make-test-recordings --only straight"]
    assert made.outcome is not None and made.outcome["success"] is True
