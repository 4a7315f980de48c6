"""redline-bench-sim: ms per camera frame, us per physics + control step and per autopilot step."""

from __future__ import annotations

import json
import re

import pytest

from redline_tools.bench.sim import main

RENDERS = ["160x120 supersample 1", "160x120 supersample 2", "640x480 supersample 1"]


def test_prints_a_figure_per_frame_size_and_controller(
        capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--frames", "3", "--reps", "2", "--steps", "50"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 7, lines
    renders = [re.fullmatch(r"render (\d+x\d+ supersample \d): median ([\d.]+) ms \(of 3 frames\)",
                            line) for line in lines[:3]]
    assert all(renders), lines[:3]
    assert [m[1] for m in renders if m] == RENDERS
    steps = [re.fullmatch(r"(\w+): ([\d.]+) us per (physics \+ control step|Autopilot\.step \+ "
                          r"telemetry\(\)) \(median of 2 x 50 steps\)", line)
             for line in lines[3:]]
    assert all(steps), lines[3:]
    assert [(m[1], m[3]) for m in steps if m] == [
        ("simulink", "physics + control step"), ("px4", "physics + control step"),
        ("simulink", "Autopilot.step + telemetry()"), ("px4", "Autopilot.step + telemetry()")]
    assert all(float(m[2]) > 0 for m in [*renders, *steps] if m)


def test_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--frames", "2", "--reps", "1", "--steps", "20", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert (r["frames"], r["reps"], r["steps"]) == (2, 1, 20)
    assert [(f["width_px"], f["height_px"], f["supersample"]) for f in r["render"]] == [
        (160, 120, 1), (160, 120, 2), (640, 480, 1)]
    assert all(f["ms_per_frame"] > 0 for f in r["render"])
    for kind in ("physics_and_control", "autopilot"):
        assert [s["controller"] for s in r[kind]] == ["simulink", "px4"]
        assert all(s["us_per_step"] > 0 for s in r[kind])


def test_rejects_zero_repetitions(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_:
        main(["--reps", "0"])
    assert exit_.value.code == 2
    assert "must be >= 1" in capsys.readouterr().err
