"""Camera faults with real processes (``simbridge serve --camera-fault``): a frozen camera is
not followed (held, landed, exit 10, saying it froze); the camera source reconnects after a
short disconnect and the flight lands on the marker; a long one ends in the frames-stopped
hold-then-land."""

from __future__ import annotations

import pytest

from tests.support.flights import Processes, Run, Sim, assert_landed_on_marker

FRAMES_STOPPED = 10  # companion.runtime.outcome.ExitCode, spelled out: the CLI's contract
FAULT_START_S = "4"  # after arming: the short track is being followed (offboard from ~3 s)


def _fly(procs: Processes, fault: str, timeout_s: float = 40.0) -> tuple[Sim, Run]:
    sim = procs.start_sim(procs.track(), "px4", "--camera-fault", fault)
    run = procs.run_companion("--connect", sim.connect, "--camera", sim.video_url,
                              "--no-log", timeout_s=timeout_s)
    return sim, run


@pytest.mark.realtime
def test_a_frozen_camera_holds_then_lands_and_exits_10(procs: Processes) -> None:
    sim, run = _fly(procs, f"freeze:{FAULT_START_S}:60")
    assert run.returncode == FRAMES_STOPPED, f"{run.stdout}\n{run.log()}\n{sim.log()}"
    assert "camera froze (the same frame again and again while the vehicle moved); landing " \
           "after the hold" in run.stdout
    assert "mission FOLLOWING -> HOLDING (camera froze" in run.log()
    assert run.summary["touchdown_ne_m"] is not None


@pytest.mark.realtime
def test_a_short_disconnect_reconnects_and_lands_on_the_marker(procs: Processes) -> None:
    sim, run = _fly(procs, f"disconnect:{FAULT_START_S}:0.5")
    assert "stream stalled or closed); reopening" in run.log()
    assert "frames again" in run.log()
    assert_landed_on_marker(run, sim)


@pytest.mark.realtime
def test_a_long_disconnect_holds_then_lands_and_exits_10(procs: Processes) -> None:
    sim, run = _fly(procs, f"disconnect:{FAULT_START_S}:60")
    assert run.returncode == FRAMES_STOPPED, f"{run.stdout}\n{run.log()}\n{sim.log()}"
    assert "camera frames stopped; landing after the hold" in run.stdout
    assert run.summary["touchdown_ne_m"] is not None
