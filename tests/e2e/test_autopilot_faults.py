"""The companion against an autopilot that misbehaves on purpose (``simbridge serve
--autopilot-fault``, ``--refuse-command``), with real processes on the short track: how each
flight ends, what the companion says, and its exit code."""

from __future__ import annotations

import pytest

from tests.support.flights import Processes, Run, Sim

# Exit codes of companion.runtime.outcome.ExitCode, spelled out: they are the CLI's contract.
COMMAND_REFUSED, LEFT_OFFBOARD, LINK_LOST, SAFETY = 6, 8, 11, 13
FAULT_S = "6"  # seconds after arming: about 2 s into the line (offboard starts at about 4 s)

pytestmark = pytest.mark.realtime


def _fly(procs: Processes, persona: str, *faults: str) -> tuple[Run, Sim]:
    sim = procs.start_sim(procs.track(), persona, *faults)
    return procs.run_companion("--connect", sim.connect, timeout_s=40), sim


def _says(run: Run, sim: Sim) -> str:
    return f"{run.stdout}\ncompanion:\n{run.log()}\nsimbridge:\n{sim.log()}"


def test_a_land_refused_for_good_is_held_retried_then_left_holding(procs: Processes) -> None:
    run, sim = _fly(procs, "px4", "--refuse-command", "land")
    assert run.returncode == COMMAND_REFUSED, _says(run, sim)
    assert "centred on the marker, but landing was refused for 10 s" in run.stdout
    assert "left holding in AUTO.LOITER; handed to the autopilot" in run.stdout
    assert run.log().count("holding position and asking again in 2 s") >= 4


def test_a_pilot_s_mode_switch_hands_the_vehicle_to_the_autopilot(procs: Processes) -> None:
    run, sim = _fly(procs, "ardupilot", "--autopilot-fault", f"mode:{FAULT_S}:althold")
    assert run.returncode == LEFT_OFFBOARD, _says(run, sim)
    assert "left offboard control (now ALT_HOLD)" in run.stdout
    assert "handed to the autopilot (ALT_HOLD)" in run.stdout


def test_low_battery_the_failsafe_lands_and_the_companion_says_so(procs: Processes) -> None:
    run, sim = _fly(procs, "px4", "--autopilot-fault", f"low-battery:{FAULT_S}")
    assert run.returncode == LEFT_OFFBOARD, _says(run, sim)
    assert "(now AUTO.LAND); the autopilot's battery failsafe took over" in run.stdout
    assert "Battery failsafe: critical battery level, landing" in run.stdout


def test_estimate_lost_is_not_flown_on_and_says_why(procs: Processes) -> None:
    run, sim = _fly(procs, "px4", "--autopilot-fault", f"estimate-lost:{FAULT_S}:3")
    assert run.returncode == LINK_LOST, _says(run, sim)
    assert "position telemetry stopped (no position estimate)" in run.stdout
    assert "no local position estimate" in run.stdout  # the autopilot's failsafe, passed on


def test_an_estimate_jump_is_refused_and_lands_at_once(procs: Processes) -> None:
    run, sim = _fly(procs, "ardupilot", "--autopilot-fault", f"estimate-jump:{FAULT_S}:2")
    assert run.returncode == SAFETY, _says(run, sim)
    assert "position jumped 2" in run.stdout and "landing at once" in run.stdout
    assert run.summary["touchdown_ne_m"] is not None


def test_a_reboot_in_flight_is_a_lost_link(procs: Processes) -> None:
    run, sim = _fly(procs, "ardupilot", "--autopilot-fault", f"reboot:{FAULT_S}:4")
    assert run.returncode == LINK_LOST, _says(run, sim)
    # the first symptom: position telemetry stops; held for telemetry_lost_s (2 s), then the
    # landing is asked of a vehicle that is still silent
    assert "position telemetry stopped (last sample 2.0 s ago)" in run.stdout, _says(run, sim)
