"""redline-bench-controller: microseconds per position-controller update, for each preset."""

from __future__ import annotations

import json
import re

import pytest

from redline_tools.bench.controller import main


def test_prints_a_figure_per_controller(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--reps", "2", "--steps", "200"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in lines] == ["simulink", "px4"]
    for line in lines:
        m = re.fullmatch(r"\w+ +([\d.]+) us/update \(median of 2\)", line)
        assert m, line
        assert float(m[1]) > 0


def test_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--reps", "1", "--steps", "100", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert (r["reps"], r["steps"], r["baseline"]) == (1, 100, None)
    assert [p["preset"] for p in r["presets"]] == ["simulink", "px4"]
    assert all(p["us_per_update"] > 0 for p in r["presets"])
