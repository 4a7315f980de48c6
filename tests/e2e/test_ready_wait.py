"""The companion started with a vehicle whose estimator is still booting (``simbridge serve
--ready-delay``): it waits, says what for as it changes, then flies; or, given a shorter
``--ready-timeout``, exits NOT_READY naming what it waited for."""

from __future__ import annotations

import re

import pytest

from tests.support.flights import Processes, assert_landed_on_marker

_DELAY_S = "4"


def _said_in_order(log: str, *texts: str) -> None:
    at = 0
    for text in texts:
        at = log.find(text, at)
        assert at >= 0, f"expected {texts} in that order, {text!r} missing:\n{log}"


@pytest.mark.realtime
def test_ardupilot_companion_waits_for_the_ekf_then_flies(procs: Processes) -> None:
    sim = procs.start_sim(procs.track(), "ardupilot", "--ready-delay", _DELAY_S)
    run = procs.run_companion("--connect", sim.connect, "--camera", sim.video_url,
                              "--max-time", "60")
    assert_landed_on_marker(run, sim)
    log = run.log()
    _said_in_order(log, "waiting for ArduPilot", "EKF origin not set",
                   "autopilot says: EKF3 IMU0 origin set", "position not valid (EKF_STATUS_REPORT",
                   "autopilot says: EKF3 IMU0 is using GPS", "ArduPilot ready after", "armed")
    waited = re.search(r"ArduPilot ready after ([\d.]+) s", log)
    assert waited is not None and float(waited.group(1)) >= 1.0, "nothing was waited for"


@pytest.mark.realtime
def test_mavsdk_companion_waits_for_a_position_then_flies(procs: Processes) -> None:
    sim = procs.start_sim(procs.track(), "px4", "--ready-delay", _DELAY_S)
    run = procs.run_companion("--driver", "mavsdk", "--connect", sim.connect, "--max-time", "60")
    assert_landed_on_marker(run, sim)
    _said_in_order(run.log(), "waiting for PX4", "no position (no LOCAL_POSITION_NED yet)",
                   "PX4 ready after", "armed")


@pytest.mark.realtime
def test_a_shorter_ready_timeout_exits_not_ready_with_the_reason(procs: Processes) -> None:
    sim = procs.start_sim(procs.track(), "ardupilot", "--ready-delay", "60")
    run = procs.run_companion("--connect", sim.connect, "--camera", sim.video_url,
                              "--ready-timeout", "2", timeout_s=30)
    assert run.returncode == 4, run.stdout + run.log()
    assert "NOT_READY (exit 4): ArduPilot" in run.stdout
    assert "not ready after 2 s: EKF origin not set (no GPS_GLOBAL_ORIGIN yet); position not " \
           "valid (EKF_STATUS_REPORT flags 0x0081" in run.stdout
    assert "--ready-timeout" in run.stdout
    assert "armed" not in run.log()
