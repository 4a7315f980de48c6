"""Whole lockstep missions: the issue's acceptance figures, determinism, random tracks."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numpy.typing import NDArray

from companion.core.params import DEFAULT_PRESET, preset_params
from companion.core.pilot import Pilot
from companion.flightlog import StepCall, read_flight_log
from companion.replay import replay
from simbridge.autopilot.telemetry import VehicleTelemetry
from simbridge.harness.companion_pilot import CompanionPilot
from simbridge.harness.flights import at_planner_rate, fly_recorded
from simbridge.lockstep.metrics import Metrics, compute_metrics
from simbridge.lockstep.runner import LockstepParams, PilotOutput, fly
from simbridge.sensors.camera import CameraParams
from simbridge.world.track import Track, builtin_track, random_track


def mission(track: Track, name: str = "paper", alpha: float | None = None,
            sim: LockstepParams | None = None) -> Metrics:
    sim = sim or LockstepParams()
    params = preset_params(name, alpha)
    pilot = CompanionPilot(Pilot(params, sim.camera.width_px, sim.camera.height_px))
    return compute_metrics(fly(track, pilot, sim))


def test_paper_preset_flies_the_default_track_and_lands_on_the_marker() -> None:
    m = mission(builtin_track())
    assert m.success, m.failure
    assert m.landing_error_m is not None and m.landing_error_m < 0.05
    assert m.path_error_mean_m < 0.03
    assert m.time_in_state_s.get("FOLLOWING", 0.0) > 10.0


@pytest.mark.parametrize("name", ["authors", "redline"])
def test_other_presets_fly_the_default_track(name: str) -> None:
    m = mission(builtin_track(), name)
    assert m.success, m.failure
    assert m.landing_error_m is not None and m.landing_error_m < 0.05


def test_redline_tracker_takes_a_hairpin_the_paper_misses() -> None:
    """random-18 turns by 147 degrees: the paper's sector loses the line and lands at the corner."""
    hairpin = random_track(18)
    paper, redline = mission(hairpin, "paper"), mission(hairpin, "redline")
    assert not paper.success
    assert redline.success, redline.failure


def test_alpha_sweep_keeps_the_papers_mission_time_ratios() -> None:
    times = {a: mission(builtin_track(), alpha=a).mission_time_s for a in (0.03, 0.04, 0.05)}
    assert all(t is not None for t in times.values()), times
    t3, t4, t5 = (times[a] or 0.0 for a in (0.03, 0.04, 0.05))
    assert t3 > t4 > t5
    assert t3 / t5 == pytest.approx(47 / 30, rel=0.2)
    assert t4 / t5 == pytest.approx(34 / 30, rel=0.2)


def test_same_seed_same_metrics() -> None:
    a = mission(builtin_track(), sim=LockstepParams(seed=5)).as_dict()
    b = mission(builtin_track(), sim=LockstepParams(seed=5)).as_dict()
    for volatile in ("wall_time_s", "real_time_factor"):
        a.pop(volatile), b.pop(volatile)
    assert a == b


class FrameTimes:
    """A pilot that notes the time of every frame it is given."""

    def __init__(self, pilot: CompanionPilot) -> None:
        self.pilot = pilot
        self.t_s: list[float] = []

    def on_frame(self, t_s: float, frame_rgb: NDArray[np.uint8]) -> None:
        self.t_s.append(t_s)
        self.pilot.on_frame(t_s, frame_rgb)

    def step(self, t_s: float, telemetry: VehicleTelemetry) -> PilotOutput:
        return self.pilot.step(t_s, telemetry)


def test_a_30_hz_camera_flies_the_default_track_with_frames_stamped_at_capture() -> None:
    """30 fps does not divide the 200 Hz step: each frame is taken on the first step at or
    after n / 30 s and the pilot is told that step's time."""
    sim = at_planner_rate(LockstepParams(camera=CameraParams(rate_hz=30.0)),
                          preset_params(DEFAULT_PRESET))
    pilot = FrameTimes(CompanionPilot(Pilot(preset_params(DEFAULT_PRESET), 160, 120)))
    m = compute_metrics(fly(builtin_track(), pilot, sim))
    assert m.success, m.failure
    assert m.landing_error_m is not None and m.landing_error_m < 0.05
    last_step = round(m.sim_time_s * 200)
    assert m.frames == len(pilot.t_s) == last_step * 30 // 200 + 1  # every frame, none twice
    for n, t in enumerate(pilot.t_s):
        k = round(t * 200)
        assert t == k * 0.005 and k * 30 >= n * 200 > (k - 1) * 30


@pytest.mark.slow
def test_twenty_random_tracks_with_the_default_preset() -> None:
    results = {seed: mission(random_track(seed), DEFAULT_PRESET) for seed in range(20)}
    failures = {s: m.failure for s, m in results.items() if not m.success}
    assert all(m.failure for m in results.values() if not m.success)  # a failure says why
    assert len(failures) <= 1, failures


@pytest.mark.realtime  # two processes: the same JSON whatever the hash seed
def test_cli_json_is_identical_run_to_run() -> None:
    cmd = [sys.executable, "-m", "simbridge", "fly", "--json", "--seed", "3", "--no-log"]
    runs = [json.loads(subprocess.run(cmd, capture_output=True, text=True, check=True).stdout)
            for _ in range(2)]
    for r in runs:
        r.pop("wall_time_s"), r.pop("real_time_factor")
    assert runs[0] == runs[1]
    assert runs[0]["success"] is True
    for key in ("mission_time_s", "path_error_mean_m", "path_error_rms_m", "path_error_max_m",
                "landing_error_m", "time_in_state_s", "sim_time_s"):
        assert key in runs[0]


def test_the_hough_baseline_flies_the_default_track_and_its_log_replays(tmp_path: Path) -> None:
    """The peer baseline (docs/design.md, 'The hough baseline') completes the competition's
    track over the line, not across its corners, yawing to the line (the last strip heads about
    120 degrees), and replays bit for bit."""
    log_file = tmp_path / "flight.mcap"
    rec = fly_recorded(builtin_track(), preset_params("hough"), LockstepParams(), log_file,
                       preset="hough")
    m = compute_metrics(rec)
    assert m.success, m.failure
    assert m.line_covered >= 0.97  # a success covers 0.9; a fit of the whole view cut to 0.92
    assert m.landing_error_m is not None and m.landing_error_m < 0.10
    assert m.time_in_state_s.get("FOLLOWING", 0.0) > 10.0
    flight = read_flight_log(log_file)
    last_yaw = [c.telemetry.yaw_rad for c in flight.calls if isinstance(c, StepCall)][-1]
    assert abs(math.degrees(last_yaw) - 120) < 15
    report = replay(flight)
    assert report.identical, report.first and report.first.describe()
