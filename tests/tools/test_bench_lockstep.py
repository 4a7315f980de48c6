"""redline-bench-lockstep: a whole lockstep mission's real-time factor, median over runs."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from redline_tools.bench.lockstep import main


def test_prints_the_real_time_factor(short_track: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--runs", "2", "--track", str(short_track)]) == 0
    line = capsys.readouterr().out
    m = re.fullmatch(r"short: ([\d.]+) s simulated; wall ([\d.]+) s median of 2; real-time "
                     r"factor (\d+)x \(min (\d+)x\)\n", line)
    assert m, line
    assert float(m[1]) > 0 and float(m[2]) > 0 and int(m[3]) >= int(m[4]) > 0


def test_json(short_track: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--runs", "1", "--track", str(short_track), "--preset", "paper", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert (r["track"], r["runs"]) == ("short", 1)
    assert r["real_time_factor_median"] == r["real_time_factor_min"] == pytest.approx(
        r["sim_time_s"] / r["wall_time_s_median"])
