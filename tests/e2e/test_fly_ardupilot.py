"""simbridge as ArduPilot Copter (tcp, like SITL's SERIAL0) + ``companion run`` (pymavlink)."""

from __future__ import annotations

import pytest

from tests.support.flights import Processes, assert_landed_on_marker


@pytest.mark.realtime
def test_ardupilot_mission_lands_on_the_marker(procs: Processes) -> None:
    sim = procs.start_sim(procs.track(), "ardupilot")
    run = procs.run_companion("--connect", sim.connect, "--camera", sim.video_url,
                              "--max-time", "60")
    assert_landed_on_marker(run, sim)
    log = run.log()
    assert "connected to ArduPilot" in log
    assert "mode GUIDED" in log and "mode LAND" in log  # ArduPilot's sequence, not PX4's
    assert run.summary["autopilot"] == "ArduPilot"
