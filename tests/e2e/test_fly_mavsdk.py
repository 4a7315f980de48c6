"""simbridge as PX4 + ``companion run --driver mavsdk`` (the real MAVSDK 4 library)."""

from __future__ import annotations

import pytest

from tests.support.flights import Processes, assert_landed_on_marker


@pytest.mark.realtime
def test_mavsdk_driver_mission_lands_on_the_marker(procs: Processes) -> None:
    sim = procs.start_sim(procs.track(), "px4")
    run = procs.run_companion("--driver", "mavsdk", "--connect", sim.connect,
                              "--max-time", "60")
    assert_landed_on_marker(run, sim)
    log = run.log()
    assert "MAVSDK connected to PX4" in log
    assert f"MAVLink camera advertises {sim.video_url}" in log
