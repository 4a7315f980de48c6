"""The real-time mission (companion.runtime) over an in-memory vehicle link, on a stepped clock.

The fakes (tests/support/mission_fakes.py) are a kinematic vehicle with an autopilot's rules, a
5 Hz camera and a scripted pilot. These tests pin the runtime's sequencing and its reactions to
trouble, in simulated seconds (the setpoint stream's thread takes turns with the mission loop);
the end-to-end flights in tests/e2e prove the same over real sockets.
"""

from __future__ import annotations

import pytest

from companion.adapters.camera import CameraError, Frame
from companion.adapters.vehicle_link import NoHeartbeat, NotReady, VehicleLink
from companion.core.params import PilotParams
from companion.core.types import MissionState, Setpoint
from companion.runtime.context import FrameSourceLike
from companion.runtime.mission import Mission
from companion.runtime.outcome import ExitCode, Outcome
from companion.runtime.params import RuntimeParams
from tests.support.clock import SteppedClock
from tests.support.mission_fakes import FakeCamera, FakeVehicleLink, Faults, ScriptedPilot


def link_with(faults: Faults | None = None) -> FakeVehicleLink:
    return FakeVehicleLink(SteppedClock(), faults or Faults())


def fly(link: FakeVehicleLink, pilot: ScriptedPilot | None = None, on_interrupt: str = "land",
        interrupt_after: str | None = None, camera_error: bool = False) -> Outcome:
    """Fly a mission on the link's clock; ``interrupt_after``: Ctrl-C 0.5 s after that call."""
    clock = link.clock
    assert isinstance(clock, SteppedClock)

    def camera(_: VehicleLink) -> tuple[FrameSourceLike, Frame]:
        if camera_error:
            raise CameraError("no camera here")
        source = FakeCamera(link.clock)
        frame = source.latest()
        assert frame is not None
        return source, frame

    mission = Mission(link, camera, PilotParams(), RuntimeParams(on_interrupt=on_interrupt,
                      max_time_s=60.0), clock, lambda p, w, h: pilot or ScriptedPilot())
    if interrupt_after is not None:
        link.after(interrupt_after, 0.5, mission.interrupt)
    with clock:
        return mission.run()


def test_mission_sequence_streams_before_offboard_and_lands_disarmed() -> None:
    link = link_with()
    out = fly(link)
    assert out.code is ExitCode.OK, out.summary_line()
    names = link.names()
    assert names[:4] == ["connect", "wait_ready", "arm", "takeoff"]
    assert names.index("start_offboard") < names.index("land") < names.index("disarm")
    assert names[-1] == "close"
    first_sp = link.setpoints[0][0]
    offboard_s = next(t for t, n in link.calls if n == "start_offboard")
    takeoff_s = next(t for t, n in link.calls if n == "takeoff")
    assert first_sp - takeoff_s >= 0.8  # streaming starts once the take-off reached ~1 m
    assert offboard_s - first_sp >= RuntimeParams().offboard_prestream_s
    land_s = next(t for t, n in link.calls if n == "land")
    assert all(t <= land_s + 0.05 for t, _ in link.setpoints)  # the stream stops at LAND
    rate = len([t for t, _ in link.setpoints if offboard_s < t < land_s]) / (land_s - offboard_s)
    assert rate >= 20.0  # PX4 needs > 2 Hz, MAVSDK-like clients send 20 Hz; we send 50
    assert out.touchdown_ne_m == (0.0, 0.0) and out.mission_time_s is not None
    assert "landed on the marker" in out.summary_line()


def test_the_loop_keeps_its_pace_while_the_offboard_switch_waits_for_the_heartbeat() -> None:
    """PX4 shows OFFBOARD in its next 1 Hz heartbeat: while the switch waits, the pilot is still
    stepped (the setpoints keep moving, not one repeated) and the stream keeps its 50 Hz."""
    link = link_with(Faults(offboard_shown_after_s=0.6))
    out = fly(link)
    assert out.code is ExitCode.OK, out.summary_line()
    asked_s = next(t for t, n in link.calls if n == "start_offboard")
    waiting = [sp.north_m for t, sp in link.setpoints if asked_s < t < asked_s + 0.6]
    assert len(waiting) >= 25  # 50 Hz
    assert len(set(waiting)) >= 20, "the loop stalled: the same setpoint over and over"
    assert out.stream["setpoint_gap_max_s"] is not None
    assert out.stream["setpoint_gap_max_s"] <= 1 / 50 + 1e-6


def test_offboard_refused_lands_and_exits_7_with_the_reason() -> None:
    link = link_with(Faults(refuse_offboard=True))
    out = fly(link)
    assert out.code is ExitCode.OFFBOARD_REJECTED
    assert "Offboard refused: no setpoint stream" in out.message
    assert "land" in link.names() and out.touchdown_ne_m is not None


def test_arm_refused_exits_6_and_never_takes_off() -> None:
    link = link_with(Faults(refuse_arm=True))
    out = fly(link)
    assert out.code is ExitCode.COMMAND_REFUSED
    assert "Arming denied: no fun" in out.message
    assert "takeoff" not in link.names() and not link.setpoints


def test_a_take_off_refused_in_the_air_is_landed_not_left_hovering() -> None:
    link = link_with(Faults(takeoff_ack_lost=True))
    out = fly(link)
    assert out.code is ExitCode.COMMAND_REFUSED
    assert out.message.endswith("but the vehicle is in the air: landing was commanded")
    assert link.names()[-2:] == ["land", "close"] and "disarm" not in link.names()


def test_leaving_offboard_stops_commanding_and_exits_8() -> None:
    link = link_with(Faults(leave_offboard_after_s=0.3))
    out = fly(link, ScriptedPilot(follow_s=30.0))
    assert out.code is ExitCode.LEFT_OFFBOARD
    assert "now HOLD" in out.message and "Failsafe: offboard lost" in out.message
    assert "land" not in link.names()  # the autopilot (or the pilot) is in charge now
    n = len(link.setpoints)
    link.clock.sleep(5.0)  # a stream left running would send meanwhile
    assert len(link.setpoints) == n, "setpoints kept streaming after the companion let go"


def test_ctrl_c_hold_hands_over_to_the_autopilot_and_exits_130() -> None:
    link = link_with()
    out = fly(link, ScriptedPilot(follow_s=30.0), on_interrupt="hold",
              interrupt_after="start_offboard")
    assert out.code is ExitCode.INTERRUPTED
    assert link.mode == "HOLD" and "land" not in link.names()
    assert "holding" in out.message and link.armed


def test_ctrl_c_land_lands_and_exits_130() -> None:
    link = link_with()
    out = fly(link, ScriptedPilot(follow_s=30.0), interrupt_after="start_offboard")
    assert out.code is ExitCode.INTERRUPTED
    assert "land" in link.names() and not link.armed


def test_telemetry_stopping_lands_and_exits_11() -> None:
    link = link_with(Faults(telemetry_stops_after_s=4.0))
    out = fly(link, ScriptedPilot(follow_s=30.0))
    assert out.code is ExitCode.LINK_LOST
    assert "position telemetry stopped" in out.message
    assert "land" in link.names() and not link.armed


def test_a_telemetry_gap_shorter_than_telemetry_lost_s_holds_and_carries_on() -> None:
    link = link_with(Faults(telemetry_gap_s=(4.0, 5.5)))  # 1.5 s < telemetry_lost_s 2 s
    out = fly(link, ScriptedPilot(follow_s=8.0))
    assert out.code is ExitCode.OK, out.summary_line()
    during = {sp for t, sp in link.setpoints if 4.0 + 0.6 < t - (link._takeoff_s or 0.0) < 5.5}
    assert during == {Setpoint(0.0, 0.0, -1.1, 0.0)}  # held where the vehicle last was


def test_land_refused_holds_with_setpoints_and_asks_again() -> None:
    link = link_with(Faults(refuse_land_times=1))
    out = fly(link)
    assert out.code is ExitCode.OK, out.summary_line()
    lands = [t for t, n in link.calls if n == "land"]
    assert len(lands) == 2 and lands[1] - lands[0] >= 1.9
    held = [sp for t, sp in link.setpoints if lands[0] < t < lands[1]]
    assert held, "no setpoints while refused"
    assert set(held) == {Setpoint(0.0, 0.0, -1.1, 0.0)}  # the pilot's hold, inside its fence


def test_vision_landing_off_the_marker_is_not_success() -> None:
    link = link_with()
    out = fly(link, ScriptedPilot(end=MissionState.SAFE_LANDING, reason="line lost; landing"))
    assert out.code is ExitCode.LINE_LOST
    assert "landed off the marker" in out.message


def test_a_marker_never_centred_lands_near_it_and_exits_14() -> None:
    reason = "marker not centred within 15 s: landing where it is"
    out = fly(link_with(), ScriptedPilot(end=MissionState.LANDING, reason=reason))
    assert out.code is ExitCode.NOT_CENTRED
    assert out.message == f"{reason}; landed near the marker"


def test_a_safety_landing_exits_13_saying_why() -> None:
    reason = "setpoint (12.00, 0.00, -1.10) m outside the fence; landing after the hold"
    out = fly(link_with(), ScriptedPilot(end=MissionState.SAFE_LANDING, reason=reason,
                                         safety_fault="setpoint outside the fence"))
    assert out.code is ExitCode.SAFETY
    assert out.message == f"{reason}; landed off the marker"


@pytest.mark.parametrize(("error", "code"), [
    (NoHeartbeat("udpin:0.0.0.0:14540", 1.0, "check it"), ExitCode.NO_VEHICLE),
    (NotReady("no LOCAL_POSITION_NED"), ExitCode.NOT_READY),
])
def test_preflight_trouble_exits_before_arming(error: Exception, code: ExitCode) -> None:
    link = link_with(Faults(wait_ready_error=error))
    out = fly(link)
    assert out.code is code and str(error) in out.message
    assert "arm" not in link.names()


def test_camera_trouble_exits_5_before_arming() -> None:
    link = link_with()
    out = fly(link, camera_error=True)
    assert out.code is ExitCode.CAMERA and "no camera here" in out.message
    assert "arm" not in link.names()


def test_land_refused_for_good_is_left_holding_under_the_autopilot_and_exits_6() -> None:
    link = link_with(Faults(refuse_land_times=1000))
    out = fly(link)
    assert out.code is ExitCode.COMMAND_REFUSED, out.summary_line()
    lands = [t for t, n in link.calls if n == "land"]
    assert len(lands) == 6 and lands[-1] - lands[0] >= RuntimeParams().land_refused_give_up_s
    assert link.names()[-1:] == ["close"] and "hold" in link.names() and link.mode == "HOLD"
    assert "landing was refused for 10 s" in out.message
    assert "left holding in HOLD; handed to the autopilot" in out.message
    assert max(t for t, _ in link.setpoints) <= lands[-1] + 0.05  # held with setpoints, then let go
