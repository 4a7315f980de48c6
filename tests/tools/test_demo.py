"""redline-demo (``make demo``): the companion against simbridge over MAVLink, two processes."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from redline_tools.demo import main


@pytest.mark.realtime
def test_the_demo_flies_over_mavlink_shows_the_view_and_ends_with_metrics_and_log(
        short_track: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "demo"
    assert main(["--track", str(short_track), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "open the live view at http://127.0.0.1:" in printed
    assert "companion: OK (exit 0): landed on the marker" in printed
    assert "touch-down (truth): landed on the marker; landing error" in printed
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["success"] is True and metrics["landing_error_m"] < 0.10
    log_dir = json.loads((out / "summary.json").read_text())["log_dir"]
    assert Path(log_dir).parent == out.resolve() and (Path(log_dir) / "flight.mcap").exists()
    assert f"flight log: {log_dir}" in printed
