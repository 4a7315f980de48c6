"""redline-bench-view: frame-to-setpoint latency with the live view open and closed."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from redline_tools.bench.view import main


@pytest.mark.realtime
def test_compares_the_latency_with_the_view_open_and_closed(
        short_track: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--track", str(short_track), "--runs", "1", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["view_updates_per_s"] >= 10
    for way in ("closed", "open"):
        assert 0 < r[f"{way}_frame_to_setpoint_median_ms"] <= r[f"{way}_frame_to_setpoint_p99_ms"]
    assert r["open_over_closed"] == pytest.approx(
        r["open_frame_to_setpoint_median_ms"] / r["closed_frame_to_setpoint_median_ms"])
