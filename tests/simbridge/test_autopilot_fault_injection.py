"""Autopilot faults on purpose (simbridge/autopilot/faults.py,
simbridge/mavlink/fault_injection.py): each fault on the PX4 and ArduPilot personas in process,
on simulated time, and the options that ask for them."""

from __future__ import annotations

import argparse
import math

import pytest
from pymavlink.dialects.v20 import all as mav

from simbridge.autopilot.faults import AutopilotFault, FaultSchedule, parse_autopilot_fault
from simbridge.autopilot.modes import FlightMode
from simbridge.cli.autopilot_faults import add_autopilot_fault_arguments, fault_injection
from simbridge.mavlink.fault_injection import (
    ESTIMATE_LOST_TEXT,
    LOW_BATTERY_TEXT,
    CommandFaults,
    FaultInjection,
)
from tests.support.persona_sim import AUTO_LAND, AUTO_LOITER, GUIDED, OFFBOARD, Sim

LOITER, ALT_HOLD, LAND = 5, 2, 9
POSCTL = 3 << 16


def _faulty(persona: str, *faults: str, refuse: frozenset[str] = frozenset(),
            ignore: frozenset[str] = frozenset()) -> Sim:
    sim = Sim(persona)
    sim.persona.faults = FaultInjection([parse_autopilot_fault(f) for f in faults],
                                        CommandFaults(refuse, ignore))
    return sim


def _streaming(persona: str, fault: str) -> Sim:
    """A vehicle with ``fault`` flying offboard at sim.t = 4 s, every stream asked at 20 Hz
    (ArduPilot streams nothing unasked); nothing sent yet since."""
    sim = _faulty(persona, fault)
    sim.send(mav.MAVLink_request_data_stream_message(1, 1, mav.MAV_DATA_STREAM_ALL, 20, 1))
    _offboard(sim)
    sim.link.sent = []
    return sim


def _offboard(sim: Sim) -> None:
    """Arm (at sim.t = 0), take off and fly offboard / guided over the take-off point until
    sim.t = 4 s."""
    sim.fly_offboard()
    assert sim.ap.mode is FlightMode.OFFBOARD


# ------------------------------------------------------------------ parsing and scheduling
def test_faults_parse_and_bad_ones_say_what_is_wrong() -> None:
    assert parse_autopilot_fault("mode:12:Hold") == AutopilotFault("mode", 12.0, mode="hold")
    assert parse_autopilot_fault("estimate-jump:5:-2.5").amount == -2.5
    assert parse_autopilot_fault("low-battery:3") == AutopilotFault("low-battery", 3.0)
    for bad, says in (("smoke:1", "unknown autopilot fault"), ("reboot:1", "reboot:START:VALUE"),
                      ("low-battery:1:2", "low-battery:START"), ("reboot:x:2", "not a number"),
                      ("reboot:-1:2", ">= 0"), ("estimate-lost:1:0", "> 0"),
                      ("estimate-lost:1:nan", "finite"), ("mode:1:", "name the mode")):
        with pytest.raises(ValueError, match=says):
            parse_autopilot_fault(bad)


def test_faults_count_from_the_first_arming_and_start_once() -> None:
    lost = AutopilotFault("estimate-lost", 2.0, amount=1.0)
    schedule = FaultSchedule([lost, AutopilotFault("low-battery", 1.0)])
    assert schedule.step(5.0, armed=False) == []
    assert schedule.step(10.0, armed=True) == []
    assert [f.kind for f in schedule.step(11.0, armed=False)] == ["low-battery"]
    assert schedule.step(12.0, armed=True) == [lost]
    assert schedule.step(12.5, armed=True) == []
    assert schedule.active("estimate-lost", 12.9) and not schedule.active("estimate-lost", 13.0)
    assert schedule.active("low-battery", 1e6)


def test_the_options_build_the_injection_and_check_the_persona_s_modes() -> None:
    parser = argparse.ArgumentParser()
    add_autopilot_fault_arguments(parser)
    args = parser.parse_args(["--autopilot-fault", "mode:3:position", "--refuse-command", "land",
                              "--ignore-command", "arm"])
    px4, ardupilot = Sim("px4").persona.stack, Sim("ardupilot").persona.stack
    injection = fault_injection(args, px4)
    assert injection.commands == CommandFaults(frozenset({"land"}), frozenset({"arm"}))
    with pytest.raises(ValueError, match="not a ardupilot mode a pilot can switch to"):
        fault_injection(args, ardupilot)
    with pytest.raises(SystemExit):
        parser.parse_args(["--refuse-command", "fly"])


# ------------------------------------------------------------------ commands
@pytest.mark.parametrize("persona", ["px4", "ardupilot"])
def test_a_refused_command_is_denied_and_an_ignored_one_never_answered(persona: str) -> None:
    sim = _faulty(persona, refuse=frozenset({"arm"}), ignore=frozenset({"takeoff"}))
    assert sim.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_DENIED
    assert not sim.ap.armed
    assert sim.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0) == 0  # disarming still answers
    sim.link.sent = []
    sim.send(mav.MAVLink_command_long_message(1, 1, mav.MAV_CMD_NAV_TAKEOFF, 0, *[0.0] * 7))
    assert not sim.link.take("COMMAND_ACK")


@pytest.mark.parametrize(("persona", "land_mode"), [("px4", (4, 6)), ("ardupilot", (LAND,))])
def test_a_refused_land_refuses_the_land_mode_too(persona: str,
                                                  land_mode: tuple[int, ...]) -> None:
    sim = _faulty(persona, refuse=frozenset({"land"}))
    _offboard(sim)
    assert sim.command(mav.MAV_CMD_NAV_LAND) == mav.MAV_RESULT_DENIED
    assert sim.command(mav.MAV_CMD_DO_SET_MODE, 1, *land_mode) == mav.MAV_RESULT_DENIED
    assert sim.ap.mode is FlightMode.OFFBOARD
    assert any("denied (--refuse-command)" in t for t in sim.texts())
    assert sim.command(mav.MAV_CMD_DO_SET_MODE, 1, math.nan) == mav.MAV_RESULT_FAILED  # no mode


# ------------------------------------------------------------------ autopilot faults
@pytest.mark.parametrize(("persona", "name", "shown"), [
    ("px4", "hold", AUTO_LOITER), ("px4", "position", POSCTL), ("px4", "land", AUTO_LAND),
    ("ardupilot", "loiter", LOITER), ("ardupilot", "althold", ALT_HOLD),
    ("ardupilot", "land", LAND)])
def test_a_pilot_switches_the_mode(persona: str, name: str, shown: int) -> None:
    sim = _faulty(persona, f"mode:4.5:{name}")
    _offboard(sim)
    assert sim.persona.heartbeat_fields()[1] in (OFFBOARD, GUIDED)
    sim.run(1.0)
    assert sim.persona.heartbeat_fields()[1] == shown
    assert f"Pilot switched the mode to {name}" in sim.texts() or name == "land"


@pytest.mark.parametrize("persona", ["px4", "ardupilot"])
def test_estimate_lost_stops_local_position_and_the_failsafe_lands(persona: str) -> None:
    sim = _streaming(persona, "estimate-lost:4.2:1.5")
    sim.run(0.5)  # to t = 4.5 s: lost since 4.2 s
    assert sim.ap.mode is FlightMode.LAND
    assert sim.ap.failsafe_reason == "local position estimate lost"
    assert ESTIMATE_LOST_TEXT in sim.texts()
    sim.link.sent = []
    sim.run(1.0)
    sent = {m.get_type() for m in sim.link.sent}
    assert "ATTITUDE" in sent and not sent & {"LOCAL_POSITION_NED", "GLOBAL_POSITION_INT"}
    sim.run(0.3)  # back after 1.5 s; the vehicle keeps landing
    assert sim.link.take("LOCAL_POSITION_NED") and sim.ap.mode is FlightMode.LAND


@pytest.mark.parametrize("persona", ["px4", "ardupilot"])
def test_estimate_jump_offsets_the_estimate_north_for_good(persona: str) -> None:
    sim = _faulty(persona, "estimate-jump:4.2:2.5")
    _offboard(sim)
    sim.run(1.0)
    est, truth = sim.ap.telemetry().position_ned_m, sim.ap.ground_truth().position_ned_m
    assert est[0] - truth[0] == pytest.approx(2.5)
    assert est[1:] == truth[1:]
    sim.run(3.0)
    assert sim.ap.telemetry().position_ned_m[0] - sim.ap.ground_truth().position_ned_m[0] == (
        pytest.approx(2.5))


@pytest.mark.parametrize("persona", ["px4", "ardupilot"])
def test_low_battery_reads_critical_says_so_and_lands(persona: str) -> None:
    sim = _streaming(persona, "low-battery:4.2")
    sim.run(1.0)
    assert sim.ap.mode is FlightMode.LAND and LOW_BATTERY_TEXT in sim.texts()
    status = sim.link.take("SYS_STATUS")[-1]
    assert status.battery_remaining < 10 and status.voltage_battery < 3_500
    assert sim.heartbeat().system_status == mav.MAV_STATE_CRITICAL


@pytest.mark.parametrize("persona", ["px4", "ardupilot"])
def test_a_reboot_is_silent_drops_the_vehicle_and_comes_back_disarmed(persona: str) -> None:
    sim = _faulty(persona, "reboot:4.2:2")
    _offboard(sim)
    sim.run(0.5)  # to t = 4.5 s
    sim.link.sent = []
    sim.run(1.6)
    assert sim.link.sent == [], "a rebooting autopilot sends nothing"
    sim.link.inject(mav.MAVLink_command_long_message(1, 1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0,
                                                     1, 0, 0, 0, 0, 0, 0))
    sim.run(0.05)
    assert not sim.link.take("COMMAND_ACK"), "nor hears anything"
    assert not sim.ap.armed and sim.ap.ground_truth().altitude_m < 0.05  # fell to the floor
    sim.run(0.5)
    hb = sim.heartbeat()
    assert not hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
    assert sim.ap.landed_state.name == "ON_GROUND" and sim.ap.mode is FlightMode.HOLD
