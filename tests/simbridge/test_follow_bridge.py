"""simbridge camera --follow, the bridge: :class:`FollowBridge` on a stepped clock against a link
that hands it real (packed, then parsed) MAVLink messages, rendering real frames of a short track;
and the command line's exits.
"""

from __future__ import annotations

import argparse
import logging
import socket
import threading
from collections.abc import Iterator

import numpy as np
import pytest
from numpy.typing import NDArray
from pymavlink.dialects.v20 import all as M  # noqa: N812 (pymavlink's module is 'all')

from simbridge.cli.camera import EXIT_CONFIG, EXIT_NO_VEHICLE, add_camera_arguments, run_camera
from simbridge.follow.bridge import (
    CameraConflictError,
    FollowBridge,
    FollowParams,
    VehicleLinkLostError,
)
from simbridge.follow.truth import TruthParams
from simbridge.mavlink.camera_component import CameraComponent
from simbridge.mavlink.geo import Home
from simbridge.mavlink.link import MavlinkLink
from simbridge.sensors.camera import Camera, CameraParams
from simbridge.world.floor import FloorMap
from simbridge.world.track import parse_track_csv
from tests.support.clock import SteppedClock
from tests.support.mavlink_loopback import LoopbackLink
from tests.support.ports import free_port
from tests.support.tracks import SHORT_TRACK_CSV

SHORT_TRACK = parse_track_csv(SHORT_TRACK_CSV, "short")


class Rig:
    """A bridge following a fake vehicle (sysid 7) that hovers at 1.1 m over the line's start."""

    def __init__(self, latency_s: float = 0.05, **params: object) -> None:
        params.setdefault("origin_ne_m", (0.0, 0.0))
        params.setdefault("truth", TruthParams(wait_s=0.0))  # the estimate, unless a test asks
        self.link = LoopbackLink("fake:link", peer=(7, 1), sysid=0)
        self.frames: list[tuple[float, NDArray[np.uint8]]] = []
        cam = CameraParams(rate_hz=5.0, latency_s=latency_s)
        self.clock = SteppedClock()
        self.bridge = FollowBridge(
            FollowParams(**params),  # type: ignore[arg-type]
            self.link, Camera(cam, FloorMap(SHORT_TRACK)),
            lambda f, t: self.frames.append((t, f)),
            CameraComponent(cam, "http://127.0.0.1:1/stream.mjpg"),
            clock=self.clock.now,
        )
        self.position = (0.3, 0.0, -1.1)  # over the first strip
        self.telemetry = True
        self.true_position: tuple[float, float, float] | None = None  # SIM_STATE's, if sent

    def heartbeat(self) -> None:
        self.link.inject(M.MAVLink_heartbeat_message(
            M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 4, M.MAV_STATE_ACTIVE, 3))

    def run(self, seconds: float, step_s: float = 0.005) -> None:
        """Advance the clock; the vehicle sends heartbeats at 1 Hz and telemetry at 50 Hz."""
        clock = self.clock
        end = clock.now() + seconds
        while clock.now() < end - 1e-9:
            k = round(clock.now() / step_s)
            if k % round(1.0 / step_s) == 0:
                self.heartbeat()
            if self.telemetry and k % round(0.02 / step_s) == 0:
                ms = round(clock.now() * 1000)
                n, e, d = self.position
                self.link.inject(M.MAVLink_local_position_ned_message(ms, n, e, d, 0, 0, 0))
                self.link.inject(M.MAVLink_attitude_message(ms, 0, 0, 0, 0, 0, 0))
                if self.true_position is not None:
                    self.link.inject(_sim_state(self.true_position))
            if self.true_position is not None and k % round(1.0 / step_s) == 100:  # at 0.5 s
                lat, lon, alt = HOME.to_global(0.0, 0.0, 0.0)
                self.link.inject(M.MAVLink_home_position_message(
                    round(lat * 1e7), round(lon * 1e7), round(alt * 1e3), 0, 0, 0,
                    (1, 0, 0, 0), 0, 0, 0))
            self.bridge.step(clock.now())
            clock.sleep(step_s)

    def sent_to_autopilot(self) -> list[M.MAVLink_message]:
        return [m for m in self.link.sent
                if getattr(m, "target_system", None) == 7 and m.target_component == 1]


HOME = Home()


def _sim_state(ned: tuple[float, float, float]) -> M.MAVLink_message:
    lat, lon, alt = HOME.to_global(*ned)
    return M.MAVLink_sim_state_message(1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, lat, lon, alt,
                                       0, 0, 0, 0, 0, round(lat * 1e7), round(lon * 1e7))


@pytest.fixture
def rig() -> Iterator[Rig]:
    yield Rig()


def _red_fraction(frame: NDArray[np.uint8]) -> float:
    r, g = frame[..., 0].astype(int), frame[..., 1].astype(int)
    return float(((r > 200) & (g < 80)).mean())


def test_bridge_serves_frames_at_the_camera_rate_showing_the_line_under_the_vehicle(
        rig: Rig) -> None:
    rig.run(2.0)
    assert rig.link.sysid == 7  # the camera took the vehicle's system id
    times = [t for t, _ in rig.frames]
    assert 8 <= len(times) <= 10
    np.testing.assert_allclose(np.diff(times), 0.2, atol=0.006)
    assert rig.bridge.stats.frames_interpolated == len(times)  # latency 50 ms > 20 ms period
    frame = rig.frames[-1][1]
    assert frame.shape == (120, 160, 3)
    assert _red_fraction(frame[50:70, 74:86]) > 0.9  # the strip runs under the vehicle...
    assert _red_fraction(frame[50:70, :40]) == 0.0  # ...and nowhere else at its height


def test_by_default_the_track_starts_under_the_vehicle_where_the_bridge_started() -> None:
    rig = Rig(origin_ne_m=None)
    rig.position = (5.0, -3.0, -1.1)  # wherever the vehicle is: the track's (0, 0) goes there
    rig.run(1.0)
    red = _red_fraction
    frame = rig.frames[-1][1]
    assert red(frame[:55, 74:86]) > 0.9 and red(frame[65:, :]) == 0.0  # strip ahead only


def test_an_offset_moves_the_track_away_from_the_vehicle() -> None:
    rig = Rig(origin_ne_m=(5.0, 5.0))  # track 5 m away: nothing red under the vehicle
    rig.run(1.0)
    assert rig.frames and _red_fraction(rig.frames[-1][1]) == 0.0


def test_bridge_withholds_frames_while_telemetry_is_stale_and_says_why(
        rig: Rig, caplog: pytest.LogCaptureFixture) -> None:
    rig.run(1.0)
    served = len(rig.frames)
    rig.telemetry = False
    with caplog.at_level(logging.INFO, logger="simbridge.follow"):
        rig.run(2.0)
        assert len(rig.frames) <= served + 1  # at most the frame already in the air
        warnings = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
        assert any("not serving frames: telemetry stale: the newest LOCAL_POSITION_NED" in w
                   for w in warnings), warnings
        rig.telemetry = True
        rig.run(1.0)
    assert len(rig.frames) >= served + 3
    assert any("serving frames again after" in r.getMessage() for r in caplog.records)
    assert rig.bridge.stats.refusal_kinds.get("stale", 0) >= 8


def test_bridge_answers_camera_requests_with_the_stream_uri(rig: Rig) -> None:
    rig.run(0.5)
    rig.link.sent.clear()
    rig.link.inject(M.MAVLink_command_long_message(
        7, 100, M.MAV_CMD_REQUEST_MESSAGE, 0, M.MAVLINK_MSG_ID_VIDEO_STREAM_INFORMATION,
        0, 0, 0, 0, 0, 0), src=(7, 191))
    rig.run(0.01)
    replies = {m.get_type(): (m, m.get_srcComponent()) for m in rig.link.sent}
    ack, ack_from = replies["COMMAND_ACK"]
    assert (ack.result, ack.target_system, ack.target_component, ack_from) == (0, 7, 191, 100)
    info, _ = replies["VIDEO_STREAM_INFORMATION"]
    assert info.uri == "http://127.0.0.1:1/stream.mjpg"


def test_bridge_only_asks_for_telemetry_and_ignores_other_clients(rig: Rig) -> None:
    # Another client's commands and setpoints (routed to the bridge's link) change nothing.
    rig.link.inject(M.MAVLink_command_long_message(7, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0,
                                                   1, 0, 0, 0, 0, 0, 0), src=(7, 191))
    rig.link.inject(M.MAVLink_set_position_target_local_ned_message(
        0, 7, 1, 1, 0x09F8, 1, 0, -1, 0, 0, 0, 0, 0, 0, 0, 0), src=(7, 191))
    rig.run(5.0)
    to_autopilot = rig.sent_to_autopilot()
    assert to_autopilot, "the bridge asks for its telemetry streams"
    assert {(m.get_type(), getattr(m, "command", None)) for m in to_autopilot} <= {
        ("COMMAND_LONG", M.MAV_CMD_SET_MESSAGE_INTERVAL), ("REQUEST_DATA_STREAM", None)}
    heartbeats = [m for m in rig.link.sent if m.get_type() == "HEARTBEAT"]
    assert 4 <= len(heartbeats) <= 6 and all(m.type == M.MAV_TYPE_CAMERA for m in heartbeats)
    assert {m.get_srcComponent() for m in rig.link.sent} == {100}  # all from the camera


def test_another_camera_with_our_id_stops_the_bridge(rig: Rig) -> None:
    rig.heartbeat()
    rig.bridge.step(0.0)
    rig.link.inject(M.MAVLink_heartbeat_message(M.MAV_TYPE_CAMERA, M.MAV_AUTOPILOT_INVALID,
                                                0, 0, 4, 3), src=(7, 100))
    with pytest.raises(CameraConflictError, match="--no-video"):
        rig.bridge.step(0.01)


# -- the command line ---------------------------------------------------------------------


def _args(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser(formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    add_camera_arguments(parser)
    help_text = parser.format_help()
    assert "(default: 50.0)" in help_text and "(default: 0.05)" in help_text
    return parser.parse_args(argv)


@pytest.mark.realtime
def test_cli_exits_3_when_no_vehicle_answers() -> None:
    port = free_port(socket.SOCK_DGRAM)
    args = _args("--follow", f"udpin:127.0.0.1:{port}", "--connect-timeout", "0.3",
                 "--video-port", "0")
    assert run_camera(args, threading.Event()) == EXIT_NO_VEHICLE


def test_cli_exits_2_on_a_bad_track() -> None:
    args = _args("--follow", "udpin:127.0.0.1:9", "--track", "/no/such/track.csv")
    assert run_camera(args, threading.Event()) == EXIT_CONFIG


@pytest.mark.realtime
def test_the_vehicle_closing_a_tcp_link_is_an_error_not_a_silent_loop() -> None:
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen(1)
        link = MavlinkLink(f"tcp:127.0.0.1:{server.getsockname()[1]}", 1,
                           tcp_lost_error=VehicleLinkLostError)
        peer, _ = server.accept()
        peer.close()  # the vehicle goes away
        with pytest.raises(VehicleLinkLostError, match="closed the MAVLink connection"):
            for _ in range(50):
                link.poll()
        link.close()


def test_frames_are_rendered_from_the_simulators_truth_when_it_differs_from_the_estimate(
        caplog: pytest.LogCaptureFixture) -> None:
    caplog.set_level(logging.INFO, "simbridge.follow.bridge")
    rig = Rig(truth=TruthParams())
    rig.true_position = (5.0, 5.0, -1.1)  # the estimate says over the strip; truth: 5 m off
    rig.run(2.0)
    assert rig.frames and all(_red_fraction(f) == 0.0 for _, f in rig.frames)
    assert "rendering from the simulator's ground truth (SIM_STATE)" in caplog.text
    assert "serving frames (pose from SIM_STATE + SIM_STATE)" in caplog.text
    asked = [(m.command, m.param1) for m in rig.sent_to_autopilot()
             if m.get_type() == "COMMAND_LONG"]
    assert (M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_SIM_STATE) in asked
    assert (M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_HOME_POSITION) in asked
    rig.true_position = (0.3, 0.0, -1.1)  # the truth over the strip: now it is seen
    rig.run(1.0)
    assert _red_fraction(rig.frames[-1][1][50:70, 74:86]) > 0.9


def test_without_truth_the_bridge_waits_then_renders_from_the_estimate(
        caplog: pytest.LogCaptureFixture) -> None:
    caplog.set_level(logging.INFO, "simbridge.follow.bridge")
    rig = Rig(truth=TruthParams(wait_s=3.0))
    rig.run(2.5)
    assert rig.frames == []  # still waiting for a truth
    assert "waiting up to 3 s for the simulator's ground truth (SIM_STATE)" in caplog.text
    rig.run(1.5)
    assert rig.frames and _red_fraction(rig.frames[-1][1][50:70, 74:86]) > 0.9
    assert ("rendering from the autopilot's estimate: no SIM_STATE within 3 s" in caplog.text)
