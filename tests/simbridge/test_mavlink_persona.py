"""The PX4 and ArduPilot personas and the camera component, in process on simulated time: real
MAVLink 2 packing and parsing, no socket (tests/support/mavlink_loopback.py)."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import all as mav

from simbridge.autopilot.autopilot import Autopilot
from simbridge.autopilot.modes import FlightMode
from simbridge.autopilot.rules import AutopilotRules
from simbridge.mavlink.ardupilot import ardupilot_persona
from simbridge.mavlink.server import MavlinkServer
from tests.support.mavlink_loopback import LoopbackLink
from tests.support.persona_sim import (
    AUTO_LAND,
    AUTO_LOITER,
    AUTO_TAKEOFF,
    OFFBOARD,
    URL,
    Sim,
)


# ------------------------------------------------------------------ PX4 persona
def test_px4_heartbeat_shows_mode_and_arming_as_px4_encodes_them() -> None:
    sim = Sim()
    hb = sim.heartbeat()
    assert (hb.type, hb.autopilot) == (mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_PX4)
    assert hb.base_mode == mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert hb.custom_mode == AUTO_LOITER
    assert sim.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    assert sim.command(mav.MAV_CMD_NAV_TAKEOFF, *[math.nan] * 7) == 0
    beats = [m for m in sim.link.sent if m.get_type() == "HEARTBEAT"]
    assert all(b.custom_mode != AUTO_TAKEOFF for b in beats), "PX4 has no heartbeat at a switch"
    hb = sim.heartbeat()  # the next 1 Hz one shows it
    assert hb.custom_mode == AUTO_TAKEOFF and hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
    sim.run(2.0)
    assert sim.heartbeat().custom_mode == AUTO_LOITER  # PX4: after take-off, Hold
    assert sim.command(mav.MAV_CMD_NAV_LAND) == 0
    assert sim.heartbeat().custom_mode == AUTO_LAND


def test_unknown_commands_are_acked_unsupported_and_others_ignored() -> None:
    sim = Sim()
    assert sim.command(31000) == mav.MAV_RESULT_UNSUPPORTED
    sim.link.sent = []
    sim.send(mav.MAVLink_command_long_message(7, 1, 31000, 0, 0, 0, 0, 0, 0, 0, 0))
    assert not sim.link.take("COMMAND_ACK"), "a command for system 7 must not be answered"


def test_autopilot_version_answers_request_message_and_the_legacy_request() -> None:
    sim = Sim()
    for cmd, params in ((mav.MAV_CMD_REQUEST_MESSAGE, (148,)),
                        (mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, (1,))):
        assert sim.command(cmd, *params) == 0
        (version,) = [m for m in sim.link.sent if m.get_type() == "AUTOPILOT_VERSION"]
        assert version.capabilities & mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2
        assert version.capabilities & mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
        assert version.flight_sw_version >> 16 == (1 << 8) | 14  # PX4 1.14


def test_home_position_and_takeoff_altitude_parameter_as_mavsdk_reads_them() -> None:
    sim = Sim()
    sim.run(0.1)  # past the first burst of streams
    assert sim.command(mav.MAV_CMD_REQUEST_MESSAGE, 242) == 0
    (home,) = sim.link.take("HOME_POSITION")
    assert (home.latitude, home.longitude) == (473977420, 85455940)
    sim.send(mav.MAVLink_param_request_read_message(1, 1, b"MIS_TAKEOFF_ALT", -1))
    (value,) = sim.link.take("PARAM_VALUE")
    assert value.param_id == "MIS_TAKEOFF_ALT"
    assert value.param_type == mav.MAV_PARAM_TYPE_REAL32
    assert value.param_value == pytest.approx(1.1)
    sim.send(mav.MAVLink_param_set_message(1, 1, b"MIS_TAKEOFF_ALT", 0.6,
                                           mav.MAV_PARAM_TYPE_REAL32))
    (value,) = sim.link.take("PARAM_VALUE")
    assert value.param_value == pytest.approx(0.6)
    sim.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    sim.command(mav.MAV_CMD_NAV_TAKEOFF, *[math.nan] * 7)
    sim.run(4.0)
    assert sim.ap.telemetry().altitude_m == pytest.approx(0.6, abs=0.05)


def test_param_list_returns_every_parameter_with_its_index() -> None:
    sim = Sim()
    sim.send(mav.MAVLink_param_request_list_message(1, 1))
    values = sim.link.take("PARAM_VALUE")
    assert len(values) == values[0].param_count == len(sim.persona.params)
    assert sorted(v.param_index for v in values) == list(range(len(values)))
    by_name = {v.param_id: v.param_value for v in values}
    assert by_name["COM_OF_LOSS_T"] == pytest.approx(1.0)


def test_set_message_interval_changes_the_stream_rate_on_that_link() -> None:
    sim = Sim()
    sim.link.sent = []
    sim.run(1.0)
    assert len(sim.link.take("LOCAL_POSITION_NED")) == pytest.approx(30, abs=1)  # PX4 onboard
    assert sim.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, 32, 200_000) == 0  # 5 Hz
    sim.run(1.0)
    assert len(sim.link.take("LOCAL_POSITION_NED")) == pytest.approx(5, abs=1)
    assert sim.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, 32, -1) == 0  # off
    sim.run(1.0)
    assert not sim.link.take("LOCAL_POSITION_NED")
    assert sim.command(mav.MAV_CMD_GET_MESSAGE_INTERVAL, 31) == 0
    (interval,) = [m for m in sim.link.sent if m.get_type() == "MESSAGE_INTERVAL"]
    assert interval.interval_us == 20_000  # ATTITUDE_QUATERNION at PX4's 50 Hz


def test_timesync_request_is_answered_with_its_timestamp_echoed() -> None:
    sim = Sim()
    sim.run(0.5)
    sim.link.sent = []
    sim.send(mav.MAVLink_timesync_message(0, 123_456_789))
    replies = [m for m in sim.link.sent if m.get_type() == "TIMESYNC" and m.tc1 != 0]
    assert len(replies) == 1 and replies[0].ts1 == 123_456_789
    assert replies[0].tc1 == pytest.approx(sim.t * 1e9, abs=1e7)


def test_offboard_refused_without_setpoint_stream_then_accepted_with_one() -> None:
    sim = Sim()
    assert sim.command(mav.MAV_CMD_DO_SET_MODE, 1, 6) == mav.MAV_RESULT_TEMPORARILY_REJECTED
    sim.run(0.1)
    assert any("Offboard refused" in t for t in sim.texts()), sim.texts()
    sim.stream_setpoints(1.2, (0.0, 0.0, -0.5))
    assert sim.command(mav.MAV_CMD_DO_SET_MODE, 1, 6) == 0
    assert sim.heartbeat().custom_mode == OFFBOARD


def test_setpoint_loss_triggers_failsafe_with_statustext() -> None:
    sim = Sim()
    sim.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    sim.stream_setpoints(1.2, (0.0, 0.0, -0.5))
    assert sim.command(mav.MAV_CMD_DO_SET_MODE, 1, 6) == 0
    sim.stream_setpoints(1.0, (0.0, 0.0, -0.5))
    sim.link.sent = []
    sim.run(2.5)  # silence longer than COM_OF_LOSS_T = 1 s, and the next 1 Hz heartbeat
    assert any("Failsafe" in t for t in sim.texts()), sim.texts()
    beats = [m for m in sim.link.sent if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1]
    assert beats[-1].custom_mode == AUTO_LOITER
    assert beats[-1].system_status == mav.MAV_STATE_CRITICAL


def test_wrong_frame_is_reported_and_the_target_dropped() -> None:
    sim = Sim()
    every = round(0.05 / sim.ap.dt_s)
    count = [0]

    def frame0() -> None:  # a 20 Hz stream with the frame field left 0
        if count[0] % every == 0:
            sim.link.inject(mav.MAVLink_set_position_target_local_ned_message(
                0, 1, 1, 0, 0x0DF8, 0.0, 0.0, -1.0, 0, 0, 0, 0, 0, 0, 0, 0))
        count[0] += 1

    sim.link.sent = []
    sim.run(1.5, frame0)
    texts = sim.texts()
    assert "SET_POSITION_TARGET_LOCAL_NED coordinate frame 0 unsupported" in texts
    assert len(texts) <= 2, "the warning must be rate-limited, not sent at 20 Hz"
    # dropped targets are no proof of life: offboard is still refused
    assert sim.command(mav.MAV_CMD_DO_SET_MODE, 1, 6) == mav.MAV_RESULT_TEMPORARILY_REJECTED


def test_setpoints_for_another_component_are_ignored() -> None:
    sim = Sim()
    sim.send(mav.MAVLink_set_position_target_local_ned_message(
        0, 1, 55, 0, 0x0DF8, 5.0, 5.0, -1.0, 0, 0, 0, 0, 0, 0, 0, 0))
    sim.run(0.05)
    assert not sim.texts()


def test_refused_mode_answers_temporarily_rejected_with_a_reason() -> None:
    sim = Sim()
    assert sim.command(mav.MAV_CMD_DO_SET_MODE, 1, 3) == mav.MAV_RESULT_TEMPORARILY_REJECTED
    sim.run(0.05)
    assert any("Position" in t and "not possible" in t for t in sim.texts())


def test_set_mode_message_is_acked_as_px4_does() -> None:
    sim = Sim()
    sim.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    sim.link.sent = []
    sim.send(mav.MAVLink_set_mode_message(1, 1, AUTO_TAKEOFF))
    (ack,) = sim.link.take("COMMAND_ACK")
    assert (ack.command, ack.result) == (mav.MAV_CMD_DO_SET_MODE, 0)
    assert sim.ap.mode is FlightMode.TAKEOFF


def test_mavsdk_companion_sharing_our_sysid_is_served() -> None:
    sim = Sim()
    sim.link.sent = []
    sim.link.inject(mav.MAVLink_command_long_message(1, 1, 31000, 0, 0, 0, 0, 0, 0, 0, 0),
                    src=(1, 195))
    sim.server.receive(sim.t)
    (ack,) = sim.link.take("COMMAND_ACK")
    assert (ack.target_system, ack.target_component) == (1, 195)


def test_streams_report_the_vehicle_state() -> None:
    sim = Sim()
    sim.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    sim.command(mav.MAV_CMD_NAV_TAKEOFF, *[math.nan] * 7)
    sim.run(4.0)
    sim.link.sent = []
    sim.run(0.5)
    pos = [m for m in sim.link.sent if m.get_type() == "GLOBAL_POSITION_INT"][-1]
    assert pos.relative_alt == pytest.approx(1100, abs=50)  # mm
    assert pos.alt == pytest.approx(489_100, abs=50)  # 488 m home + 1.1 m
    state = [m for m in sim.link.sent if m.get_type() == "EXTENDED_SYS_STATE"][-1]
    assert state.landed_state == mav.MAV_LANDED_STATE_IN_AIR
    status = [m for m in sim.link.sent if m.get_type() == "SYS_STATUS"][-1]
    assert status.onboard_control_sensors_health & mav.MAV_SYS_STATUS_SENSOR_GPS
    assert status.onboard_control_sensors_health & mav.MAV_SYS_STATUS_PREARM_CHECK


# ------------------------------------------------------------------ camera component
def test_camera_component_advertises_the_mjpeg_stream() -> None:
    sim = Sim()
    beats = [m for m in (sim.run(1.0) or sim.link.sent)
             if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 100]
    assert beats and (beats[0].type, beats[0].autopilot) == (30, 8)
    assert sim.command(mav.MAV_CMD_REQUEST_MESSAGE, 259, compid=100) == 0
    (info,) = [m for m in sim.link.sent if m.get_type() == "CAMERA_INFORMATION"]
    assert info.flags & mav.CAMERA_CAP_FLAGS_HAS_VIDEO_STREAM
    assert (info.resolution_h, info.resolution_v) == (160, 120)
    for cmd, params in ((mav.MAV_CMD_REQUEST_MESSAGE, (269,)),
                        (mav.MAV_CMD_REQUEST_VIDEO_STREAM_INFORMATION, (1,))):
        assert sim.command(cmd, *params, compid=100) == 0
        (stream,) = [m for m in sim.link.sent if m.get_type() == "VIDEO_STREAM_INFORMATION"]
        assert stream.uri == URL and stream.get_srcComponent() == 100
    assert sim.command(mav.MAV_CMD_REQUEST_CAMERA_INFORMATION, 1, compid=100) == 0
    assert sim.command(mav.MAV_CMD_IMAGE_START_CAPTURE, compid=100) == 3


# ------------------------------------------------------------------ ArduPilot persona
def test_ardupilot_guided_arm_takeoff_target_land() -> None:
    sim = Sim("ardupilot")
    hb = sim.heartbeat()
    assert (hb.autopilot, hb.custom_mode) == (mav.MAV_AUTOPILOT_ARDUPILOTMEGA, 0)  # STABILIZE
    assert hb.system_status == mav.MAV_STATE_STANDBY
    assert sim.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    assert sim.command(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 1.0) == mav.MAV_RESULT_FAILED
    assert sim.command(mav.MAV_CMD_DO_SET_MODE, 1, 4) == 0  # GUIDED
    assert sim.command(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 0.8) == 0
    sim.run(3.0)
    hb = sim.heartbeat()
    assert hb.custom_mode == 4 and hb.system_status == mav.MAV_STATE_ACTIVE
    assert sim.ap.telemetry().altitude_m == pytest.approx(0.8, abs=0.05)
    sim.send(mav.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, mav.MAV_FRAME_LOCAL_OFFSET_NED, 3576, 0.5, 0.0, 0.0, 0, 0, 0, 0, 0, 0, 0, 0))
    sim.run(4.0)
    n, e, d = sim.ap.telemetry().position_ned_m
    assert (n, e, -d) == pytest.approx((0.5, 0.0, 0.8), abs=0.05)
    assert sim.command(mav.MAV_CMD_NAV_LAND) == 0
    assert sim.heartbeat().custom_mode == 9
    sim.run(3.0)
    assert sim.ap.telemetry().altitude_m < 0.03


def test_ardupilot_streams_nothing_until_asked_then_honours_request_data_stream() -> None:
    sim = Sim("ardupilot")
    sim.run(1.0)
    assert {m.get_type() for m in sim.link.sent} == {"HEARTBEAT"}
    sim.send(mav.MAVLink_request_data_stream_message(1, 1, mav.MAV_DATA_STREAM_POSITION, 10, 1))
    sim.link.sent = []
    sim.run(1.0)
    assert len(sim.link.take("GLOBAL_POSITION_INT")) == pytest.approx(10, abs=1)
    lazy = Sim("ardupilot", initial_stream_rate_hz=4.0)
    lazy.run(1.0)
    assert len(lazy.link.take("ATTITUDE")) == pytest.approx(4, abs=1)


def test_ardupilot_refuses_arming_in_land_and_unknown_modes() -> None:
    sim = Sim("ardupilot")
    assert sim.command(mav.MAV_CMD_DO_SET_MODE, 1, 6) == mav.MAV_RESULT_FAILED  # RTL
    assert sim.command(mav.MAV_CMD_DO_SET_MODE, 1, 9) == 0  # LAND
    assert sim.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_FAILED
    sim.run(0.05)
    assert "Arm: Mode not armable" in sim.texts()
    sim.link.sent = []
    sim.send(mav.MAVLink_set_mode_message(1, 1, 4))  # SET_MODE message: acked with its id
    assert [(a.command, a.result) for a in sim.link.take("COMMAND_ACK")] == [(11, 0)]


def test_ardupilot_ignores_targets_outside_guided() -> None:
    sim = Sim("ardupilot")
    sim.command(mav.MAV_CMD_DO_SET_MODE, 1, 4)
    sim.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    sim.command(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 0.6)
    sim.run(2.5)
    sim.command(mav.MAV_CMD_DO_SET_MODE, 1, 5)  # LOITER
    sim.send(mav.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, mav.MAV_FRAME_LOCAL_NED, 3576, 1.0, 0.0, -0.6, 0, 0, 0, 0, 0, 0, 0, 0))
    sim.run(2.0)
    assert sim.ap.telemetry().position_ned_m[0] == pytest.approx(0.0, abs=0.05)
    assert sim.heartbeat().custom_mode == 5


def test_messages_are_forwarded_between_links_as_ardupilot_routes() -> None:
    """A camera on one link, a companion on another: each hears the other through the vehicle."""
    ap = Autopilot(AutopilotRules.ardupilot(), "px4")
    companion_link, camera_link = LoopbackLink("serial0"), LoopbackLink("serial1")
    server = MavlinkServer(ardupilot_persona(ap), [companion_link, camera_link])
    camera_src, companion_src = (1, 100), (1, 195)
    camera_link.inject(mav.MAVLink_heartbeat_message(30, 8, 0, 0, 0, 3), src=camera_src)
    companion_link.inject(mav.MAVLink_heartbeat_message(18, 8, 0, 0, 0, 3), src=companion_src)
    server.receive(0.0)
    assert [m.get_srcComponent() for m in companion_link.take("HEARTBEAT")] == [100]
    assert [m.get_srcComponent() for m in camera_link.take("HEARTBEAT")] == [195]
    # The companion asks component 100 for its stream: only the camera's link carries it on.
    ask = mav.MAVLink_command_long_message(1, 100, 512, 0, 269, 0, 0, 0, 0, 0, 0)
    companion_link.inject(ask, src=companion_src)
    server.receive(0.1)
    assert [m.command for m in camera_link.take("COMMAND_LONG")] == [512]
    assert companion_link.take("COMMAND_LONG") == []
    # A command for the autopilot itself is answered, not forwarded.
    arm = mav.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
    companion_link.inject(arm, src=companion_src)
    server.receive(0.2)
    assert camera_link.take("COMMAND_LONG") == []
