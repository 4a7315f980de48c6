"""redline-bench-footprint: the companion's memory, CPU and start-up over a whole flight."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from redline_tools.bench.footprint import BUDGET_MB, main


@pytest.mark.realtime
def test_the_companion_flies_within_a_raspberry_pi_budget(
        short_track: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--track", str(short_track), "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["exit_code"] == 0 and r["frames"] > 10
    assert 30 < r["peak_rss_mb"] <= BUDGET_MB
    assert 0 < r["cpu_flight_s"] < r["cpu_total_s"]
    assert r["cpu_per_frame_ms"] > 0 and 0 < r["cpu_share_of_one_core"] < 1
    assert 0 < r["startup_to_first_frame_s"] < 30
