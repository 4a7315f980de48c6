"""simbridge camera --follow, the telemetry side: which MAVLink messages become pose samples, and
how the bridge asks the vehicle for its streams."""

from __future__ import annotations

import logging
import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import all as M  # noqa: N812 (pymavlink's module is 'all')

from simbridge.follow import telemetry
from simbridge.vehicle.rotation import euler_from_quaternion, quaternion_from_euler


def test_messages_become_samples() -> None:
    att = M.MAVLink_attitude_message(1500, 0.1, -0.2, 1.0, 0, 0, 0)
    q = telemetry.attitude_sample(att)
    assert q is not None and q.t_s == 1.5
    np.testing.assert_allclose(euler_from_quaternion(*q.quaternion), (0.1, -0.2, 1.0), atol=1e-9)
    yaw90 = quaternion_from_euler(0, 0, math.pi / 2)
    odo = M.MAVLink_odometry_message(2_000_000, M.MAV_FRAME_LOCAL_NED, M.MAV_FRAME_BODY_FRD,
                                     1, 2, -1, yaw90, 1.0, 0, 0, 0, 0, 0, [0] * 21, [0] * 21)
    p = telemetry.position_sample(odo)
    assert p is not None and p.t_s == 2.0 and p.position_ned_m == (1, 2, -1)
    assert p.velocity_ned_m_s is not None
    np.testing.assert_allclose(p.velocity_ned_m_s, (0, 1, 0), atol=1e-9)  # body forward = east
    nan_q = M.MAVLink_odometry_message(0, 1, 12, 0, 0, 0, [math.nan] * 4, 0, 0, 0, 0, 0, 0,
                                       [0] * 21, [0] * 21)
    assert telemetry.attitude_sample(nan_q) is None


def test_streams_are_asked_until_fast_enough_then_left_alone() -> None:
    req = telemetry.StreamRequester(telemetry.RequestParams(rate_hz=50, retry_s=2.0),
                                    needed_hz=10, ardupilot=True)
    first = req.due(0.0, (1, 1), {})
    assert [(m.command, m.param1, m.param2) for m in first] == [
        (511, telemetry.POSITION_ID, 20000.0), (511, telemetry.ATTITUDE_ID, 20000.0)]
    assert req.due(1.0, (1, 1), {}) == []  # not before retry_s
    second = req.due(2.0, (1, 1), {telemetry.POSITION_ID: 50.0, telemetry.ATTITUDE_ID: 3.0})
    kinds = [m.get_type() for m in second]
    assert kinds == ["COMMAND_LONG", "REQUEST_DATA_STREAM"]  # ArduPilot: the stream group too
    assert second[1].req_stream_id == M.MAV_DATA_STREAM_EXTRA1
    assert req.due(10.0, (1, 1), {telemetry.POSITION_ID: 50.0, telemetry.ATTITUDE_ID: 50.0}) == []


def test_a_refused_interval_is_asked_again_at_half_the_rate_but_not_below_need() -> None:
    req = telemetry.StreamRequester(telemetry.RequestParams(rate_hz=50), needed_hz=20)
    req.due(0.0, (1, 1), {})
    req.on_ack(M.MAV_RESULT_TEMPORARILY_REJECTED)  # the first request: LOCAL_POSITION_NED
    req.on_ack(M.MAV_RESULT_ACCEPTED)
    asked = (req.asked_hz(telemetry.POSITION_ID), req.asked_hz(telemetry.ATTITUDE_ID))
    assert asked == (25.0, 50.0)
    for _ in range(3):
        req.due(100.0 * (_ + 1), (1, 1), {})
        req.on_ack(M.MAV_RESULT_DENIED)
    assert req.asked_hz(telemetry.POSITION_ID) == 20.0


def test_a_position_not_sent_yet_is_not_blamed_on_the_stream_rate(
        caplog: pytest.LogCaptureFixture) -> None:
    req = telemetry.StreamRequester(telemetry.RequestParams(retry_s=1.0), needed_hz=10)
    with caplog.at_level(logging.INFO, logger="simbridge.follow"):
        for k in range(5):  # ATTITUDE streams; LOCAL_POSITION_NED never comes (no EKF origin)
            req.due(float(k), (1, 1), {telemetry.ATTITUDE_ID: 50.0})
    assert any("no local position estimate yet" in r.getMessage() for r in caplog.records)
    assert not [r for r in caplog.records if r.levelno >= logging.WARNING]
