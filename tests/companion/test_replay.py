"""Replay of the recorded flights in tests/data: the core decides exactly as it did in the
recording, the recorded IPS results say what a user saw, and changed parameters diverge.

The recordings come from ``redline-make-test-recordings``. When a change of the core
is meant to change its decisions, that command makes new ones (the failure names the first
decision that changed).
"""

from __future__ import annotations

import functools
import json
import math
from pathlib import Path

import numpy as np
import pytest

from companion.cli import main
from companion.config import CompanionConfig, parse_set, resolve
from companion.core.params import ParamError, PilotParams, preset
from companion.flightlog import FlightLog, StepCall, read_flight_log
from companion.flightlog.series import flight_series
from companion.replay import replay


def parse_assignment(text: str, params: PilotParams) -> PilotParams:
    """``params`` after ``--set text``."""
    return resolve(CompanionConfig(pilot=params), [parse_set(text)]).pilot


DATA = Path(__file__).resolve().parents[1] / "data"
RECORDINGS = ("straight", "corner", "degraded", "no_marker")
REGENERATE = "if the change is intended: redline-make-test-recordings"


@functools.cache
def _log(name: str) -> FlightLog:
    return read_flight_log(DATA / f"{name}.mcap")


def _frames_in(log: FlightLog, state: str) -> list[dict[str, object]]:
    """Recorded IPS results of the frames that arrived while the pilot was in ``state``."""
    current, out = "TAKEOFF", []
    for c in log.calls:
        if isinstance(c, StepCall):
            current = c.decision.state.name
        elif current == state:
            out.append(log.ips[c.call])
    return out


def _landing_error_m(log: FlightLog) -> float:
    td = flight_series(log).touchdown()
    assert td is not None, "never touched down"
    marker = [line for line in (log.track_csv or "").splitlines() if line.startswith("marker")]
    _, n, e, _ = marker[0].split(",")
    return math.dist((td[1], td[2]), (float(n), float(e)))


@pytest.mark.parametrize("name", RECORDINGS)
def test_recorded_flight_replays_bit_for_bit(name: str) -> None:
    report = replay(_log(name))
    assert report.identical, f"{report.first and report.first.describe()}; {REGENERATE}"
    assert report.summary.steps > 375 and report.summary.frames > 40  # whole missions, >= 7.5 s


def test_straight_run_sees_the_line_ahead_then_the_marker_and_lands_on_it() -> None:
    log = _log("straight")
    following = _frames_in(log, "FOLLOWING")
    seen = [r for r in following if r["flag_vtp"]]  # not: the line's end, the marker ahead
    # the line seen in every frame but the last ones, where its end comes into view
    assert len(seen) >= 0.9 * len(following) and all(r["flag_vtp"] for r in following[:-2])
    bearings = [abs(float(r["bearing_rad"])) for r in seen]  # type: ignore[arg-type]
    assert max(bearings) < math.radians(10)  # straight ahead, all the way
    approach = _frames_in(log, "END_MARKER")
    assert approach and all(r["flag_marker"] for r in approach)
    err = [abs(float(r["marker_error_px"][0])) for r in approach]  # type: ignore[index]
    assert err[-1] < err[0]  # the marker comes to the image centre
    last = log.steps[-1].decision
    assert last.state.name == "LANDED" and last.land and last.reason is None
    assert _landing_error_m(log) < 0.10


def test_sharp_corner_turns_the_search_sector_round() -> None:
    log = _log("corner")
    following = _frames_in(log, "FOLLOWING")
    bearings = [float(r["bearing_rad"]) for r in following if r["flag_vtp"]]  # type: ignore[arg-type]
    assert abs(bearings[0]) < math.radians(10)  # first north
    assert max(abs(b) for b in bearings) > math.radians(110)  # then back south-east
    assert _landing_error_m(log) < 0.10


def test_degraded_frames_are_noisy_and_dim_and_the_line_is_still_found() -> None:
    log = _log("degraded")
    frame = log.frames[5].rgb().astype(float)
    floor = frame[:20, :20, 1]  # a corner of grey floor
    assert floor.std() > 1.5 and floor.mean() < 0.8 * 128  # noise and dim light
    following = _frames_in(log, "FOLLOWING")
    assert np.mean([bool(r["flag_vtp"]) for r in following]) > 0.9
    assert _landing_error_m(log) < 0.10


def test_line_without_marker_is_searched_for_then_lands_off_the_marker() -> None:
    states = [c.decision.state.name for c in _log("no_marker").steps]
    order = list(dict.fromkeys(states))
    assert order == ["TAKEOFF", "FOLLOWING", "HOLDING", "SAFE_LANDING", "LANDED"]
    assert "END_MARKER" not in states
    held = [c.decision.setpoint for c in _log("no_marker").steps
            if c.decision.state.name == "HOLDING"]
    search_m = _log("no_marker").params.tracking.search_height_m
    assert all(sp.down_m == -search_m for sp in held)  # the search: climbed where it lost it


def test_an_erosion_wider_than_the_line_diverges_at_an_ips_field() -> None:
    log = _log("straight")  # the 10 cm line is ~14 px wide from 1 m; the marker ~29 px
    report = replay(log, parse_assignment("ips.erosion_px=18", log.params))
    assert not report.identical and report.first is not None
    assert report.first.kind == "frame" and report.first.field.startswith("ips.")
    assert report.param_changes == (("ips.erosion_px", 8, 18),)
    assert report.summary.vtp_frames_replayed < report.summary.vtp_frames_recorded / 2
    assert report.summary.first_state_change is not None  # the line lost: another state


def test_a_changed_speed_diverges_in_setpoints_not_in_the_ips() -> None:
    log = _log("corner")
    changed = parse_assignment("trajectory.speed_max_m_s=0.3", log.params)
    report = replay(log, changed)
    assert report.first is not None and report.first.field.startswith("decision.setpoint.")
    assert report.summary.frames_differing == 0 and report.summary.max_setpoint_diff_m > 0.01


def test_cli_replay_exit_codes_and_reports(capsys: pytest.CaptureFixture[str],
                                           tmp_path: Path) -> None:
    path = str(DATA / "straight.mcap")
    assert main(["replay", path]) == 0
    assert "IDENTICAL" in capsys.readouterr().out
    assert main(["replay", path, "--set", "ips.threshold=250"]) == 1
    out = capsys.readouterr().out
    assert "DIVERGED at t=" in out and "recorded" in out and "replayed" in out
    recorded = preset("redline").ips.threshold  # the recordings fly the default preset
    assert "steps per state" in out and f"parameter ips.threshold: recorded {recorded}" in out
    assert main(["replay", path, "--preset", "authors", "--json"]) == 1
    data = json.loads(capsys.readouterr().out)
    assert data["identical"] is False and data["first"]["field"]
    assert main(["replay", str(tmp_path / "missing")]) == 2
    assert "no flight log at" in capsys.readouterr().err
    assert main(["replay", path, "--set", "ips.thresold=1"]) == 2
    assert "--set ips.thresold: no such parameter 'thresold' in [ips]" in capsys.readouterr().err


def test_parameter_assignments_parse_by_field_type() -> None:
    p = preset("paper")
    assert parse_assignment("mission.hover_band_m=0.9,1.3", p).mission.hover_band_m == (0.9, 1.3)
    assert parse_assignment("ips.initial_bearing_rad=none", p).ips.initial_bearing_rad is None
    assert parse_assignment("ips.threshold=120", p).ips.threshold == 120
    assert parse_assignment("algorithm=redline", p).algorithm == "redline"
    with pytest.raises(ParamError, match="expected an integer"):
        parse_assignment("ips.threshold=1.5", p)
    with pytest.raises(ParamError, match=r"section\.field=value"):
        parse_assignment("threshold", p)
    with pytest.raises(ParamError):
        parse_assignment("ips.threshold=999", p)  # the params' own range check


def test_a_recording_cut_short_still_replays(tmp_path: Path) -> None:
    data = (DATA / "corner.mcap").read_bytes()
    (tmp_path / "cut.mcap").write_bytes(data[: len(data) * 2 // 3])
    log = read_flight_log(tmp_path / "cut.mcap")
    assert log.truncated and 0 < len(log.calls) < len(_log("corner").calls)
    assert replay(log).identical
