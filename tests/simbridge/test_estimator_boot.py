"""A persona whose estimator boots slowly (simbridge serve --ready-delay)."""

from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import all as mavlink2

from simbridge.mavlink.estimator_boot import (
    ARDUPILOT_TEXTS,
    EKF_BOOT_FLAGS,
    EKF_READY_FLAGS,
    EstimatorBoot,
)

M = mavlink2
LPN = M.MAVLINK_MSG_ID_LOCAL_POSITION_NED


def test_no_delay_is_ready_at_once_and_says_nothing() -> None:
    boot = EstimatorBoot(0.0, ARDUPILOT_TEXTS)
    assert boot.ready(0.0) and boot.origin_set(0.0) and not boot.withholds(LPN, 0.0)
    assert boot.ekf_flags(0.0) == EKF_READY_FLAGS
    assert boot.due_texts(100.0) == []


def test_the_delay_runs_from_the_first_client_message() -> None:
    boot = EstimatorBoot(4.0, ARDUPILOT_TEXTS)
    assert not boot.ready(50.0) and boot.withholds(LPN, 50.0)  # nobody connected yet
    assert boot.due_texts(50.0) == []
    boot.heard(50.0)
    boot.heard(51.0)  # later messages do not restart it
    assert boot.due_texts(50.0) == ["EKF3 IMU0 initialised"]
    assert not boot.origin_set(51.9) and boot.origin_set(52.0)
    assert boot.ekf_flags(53.9) == EKF_BOOT_FLAGS and boot.withholds(LPN, 53.9)
    assert boot.withholds(M.MAVLINK_MSG_ID_HOME_POSITION, 53.9)
    assert not boot.withholds(M.MAVLINK_MSG_ID_ATTITUDE, 50.0)
    assert boot.ready(54.0) and boot.ekf_flags(54.0) == EKF_READY_FLAGS
    assert not boot.withholds(LPN, 54.0)
    assert boot.due_texts(54.0) == ["EKF3 IMU0 tilt alignment complete",
                                    "EKF3 IMU0 MAG0 initial yaw alignment complete",
                                    "EKF3 IMU0 origin set", "EKF3 IMU0 is using GPS"]
    assert boot.due_texts(60.0) == []


def test_a_negative_delay_is_refused() -> None:
    with pytest.raises(ValueError, match="ready delay"):
        EstimatorBoot(-1.0)
