"""simbridge camera --follow, the pose side: the vehicle's pose at a frame's capture time from
its telemetry, across clock offsets, staleness and reboots, and the track's placement."""

from __future__ import annotations

import math

import numpy as np
import pytest

from simbridge.follow.pose import (
    AttitudeSample,
    NoTelemetryError,
    PoseEstimator,
    PositionSample,
    SampleStream,
    TelemetryStaleError,
    TelemetryTooSlowError,
    TimingParams,
    TrackPlacement,
    slerp,
)
from simbridge.vehicle.rotation import euler_from_quaternion, quaternion_from_euler

LEVEL = (1.0, 0.0, 0.0, 0.0)


def _yaw(q: tuple[float, float, float, float]) -> float:
    return euler_from_quaternion(*q)[2]


def _estimator(rate_hz: float = 50.0, frame_period_s: float = 0.2, offset_s: float = 0.0,
               until_s: float = 1.0, delay_s: float = 0.003) -> PoseEstimator:
    """Samples on a vehicle clock ``offset_s`` behind ours: the vehicle moves north at 1 m/s and
    yaws at 90 deg/s; each arrives ``delay_s`` after it is taken (plus a little jitter)."""
    est = PoseEstimator(TimingParams(), frame_period_s)
    rng = np.random.default_rng(0)
    n = round(until_s * rate_hz)
    for k in range(n + 1):
        tv = k / rate_hz
        arrival = tv + offset_s + delay_s + float(rng.uniform(0, 0.002))
        est.add_position("LOCAL_POSITION_NED", arrival,
                         PositionSample(tv, (tv, 0.0, -1.0), (1.0, 0.0, 0.0)))
        est.add_attitude("ATTITUDE", arrival,
                         AttitudeSample(tv, quaternion_from_euler(0.0, 0.0, math.radians(90) * tv)))
    return est


def test_pose_is_interpolated_at_the_capture_time_across_clock_offsets() -> None:
    # The vehicle's clock is 1000 s behind ours; transport delay 3 ms. A frame captured at local
    # 1000.503 s is at vehicle time ~0.5 s: 0.5 m north, yawed 45 deg.
    est = _estimator(offset_s=1000.0)
    pose = est.pose_at(1000.0 + 0.5 + 0.003)
    assert pose.position_ned_m[0] == pytest.approx(0.5, abs=0.003)
    assert math.degrees(_yaw(pose.quaternion)) == pytest.approx(45.0, abs=0.3)
    assert pose.extrapolated_s == 0.0
    assert pose.sources == ("LOCAL_POSITION_NED", "ATTITUDE")


def test_slerp_takes_the_short_way_and_stays_unit() -> None:
    qa = quaternion_from_euler(0, 0, math.radians(170))
    qb = tuple(-c for c in quaternion_from_euler(0, 0, math.radians(-170)))  # same as -170 deg
    q = slerp(qa, qb, 0.5)  # type: ignore[arg-type]
    assert abs(math.degrees(_yaw(q))) == pytest.approx(180.0, abs=1e-6)
    assert sum(c * c for c in q) == pytest.approx(1.0)


def test_pose_past_the_newest_sample_is_carried_forward_with_the_velocity() -> None:
    est = _estimator(until_s=1.0)  # newest sample at vehicle time 1.0 s
    pose = est.pose_at(1.0 + 0.003 + 0.05)
    assert pose.position_ned_m[0] == pytest.approx(1.05, abs=0.005)  # 1 m/s for 50 ms more
    assert pose.extrapolated_s == pytest.approx(0.05, abs=0.004)


def test_stale_telemetry_is_refused_naming_the_stream_and_its_age() -> None:
    est = _estimator(until_s=1.0)
    with pytest.raises(TelemetryStaleError, match=r"newest \w+ is 0\.[45]\d s older"):
        est.pose_at(1.0 + 0.5)


def test_telemetry_slower_than_the_frames_need_is_refused() -> None:
    est = _estimator(rate_hz=4.0)  # samples 0.25 s apart; frames need <= 0.1 s
    with pytest.raises(TelemetryTooSlowError, match=r"0\.250 s apart \(4\.0 Hz\).*>= 10 Hz"):
        est.pose_at(0.6)


def test_the_needed_telemetry_rate_follows_the_frame_rate() -> None:
    # 20 Hz telemetry is fine for 5 Hz frames, too slow for 30 Hz frames (one sample per frame).
    _estimator(rate_hz=20.0, frame_period_s=0.2).pose_at(0.5)
    with pytest.raises(TelemetryTooSlowError, match=">= 30 Hz"):
        _estimator(rate_hz=20.0, frame_period_s=1 / 30).pose_at(0.5)


def test_no_pose_before_two_samples_of_each_kind() -> None:
    est = PoseEstimator(TimingParams(), 0.2)
    with pytest.raises(NoTelemetryError, match="no position telemetry"):
        est.pose_at(0.0)
    est.add_position("LOCAL_POSITION_NED", 0.0, PositionSample(0.0, (0, 0, 0)))
    est.add_attitude("ATTITUDE", 0.0, AttitudeSample(0.0, LEVEL))
    with pytest.raises(NoTelemetryError, match="only one"):
        est.pose_at(0.01)


def test_a_vehicle_reboot_restarts_the_stream_and_duplicates_are_dropped() -> None:
    s: SampleStream[PositionSample] = SampleStream("LOCAL_POSITION_NED", TimingParams())
    assert s.add(10.0, PositionSample(100.0, (1, 0, 0)))
    assert not s.add(10.01, PositionSample(100.0, (1, 0, 0)))  # the same sample again
    assert s.add(11.0, PositionSample(0.5, (0, 0, 0)))  # clock jumped back: rebooted
    assert len(s) == 1 and s.resets == 1
    assert s.offset_s == pytest.approx(10.5)


def test_the_freshest_stream_answers_when_another_has_gone_quiet() -> None:
    est = _estimator(until_s=1.0)
    for k in range(60):  # ATTITUDE_QUATERNION keeps coming after ATTITUDE stopped at 1.0 s
        tv = 1.0 + k / 50
        est.add_attitude("ATTITUDE_QUATERNION", tv + 0.003, AttitudeSample(tv, LEVEL))
        est.add_position("LOCAL_POSITION_NED", tv + 0.003, PositionSample(tv, (tv, 0, -1)))
    assert est.pose_at(2.0).sources == ("LOCAL_POSITION_NED", "ATTITUDE_QUATERNION")


def test_track_placement_moves_and_turns_the_track_into_the_local_frame() -> None:
    # Track origin at local (2, 3), its north axis pointing local east (yaw 90 deg). A vehicle
    # 1 m east of the origin, heading east, is 1 m along the track's north, heading track-north.
    place = TrackPlacement((2.0, 3.0), math.radians(90), floor_down_m=0.5)
    r = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # yaw 90: body x = east
    p, r_track = place.to_track((2.0, 4.0, -0.6), r)
    np.testing.assert_allclose(p, [1.0, 0.0, -1.1], atol=1e-12)  # 1.1 m above a floor at +0.5
    np.testing.assert_allclose(r_track, np.eye(3), atol=1e-12)
