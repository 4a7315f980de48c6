"""redline-bench-realtime: two processes over MAVLink on 127.0.0.1, flown on the wall clock."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from redline_tools.bench.realtime import main


@pytest.mark.realtime
def test_measures_latency_and_setpoint_stream(
    short_track: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["--track", str(short_track), "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["exit_code"] == 0 and r["frames"] > 0 and r["mission_time_s"] > 0
    assert all(math.isfinite(v) and v > 0 for k, v in r.items() if k.endswith("_ms"))
    assert r["frame_to_setpoint_median_ms"] <= r["frame_to_setpoint_p99_ms"]
    assert r["setpoint_interval_mean_ms"] <= r["setpoint_interval_max_ms"]
