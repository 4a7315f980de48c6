"""simbridge camera --follow: poses at capture times, staleness, and the bridge against a fake link.

The bridge tests drive :class:`FollowBridge` with a fake clock and a fake link that hands it real
(packed, then parsed) MAVLink messages, and render real frames of a short track.
"""

from __future__ import annotations

import argparse
import logging
import math
import socket
import threading
from collections.abc import Iterator

import numpy as np
import pytest
from numpy.typing import NDArray
from pymavlink.dialects.v20 import all as M  # noqa: N812 (pymavlink's module is 'all')

from simbridge.cli.camera import EXIT_CONFIG, EXIT_NO_VEHICLE, add_camera_arguments, run_camera
from simbridge.follow.bridge import CameraConflictError, FollowBridge, FollowParams
from simbridge.follow.link import FollowLink, VehicleLinkLostError
from simbridge.follow.pose import (
    AttitudeSample,
    NoTelemetryError,
    PoseEstimator,
    PositionSample,
    SampleStream,
    TelemetryStaleError,
    TelemetryTooSlowError,
    TimingParams,
    TrackPlacement,
    slerp,
)
from simbridge.follow.telemetry import (
    ATTITUDE_ID,
    POSITION_ID,
    RequestParams,
    StreamRequester,
    attitude_sample,
    position_sample,
)
from simbridge.mavlink.camera_component import CameraComponent
from simbridge.sensors.camera import Camera, CameraParams
from simbridge.vehicle.rotation import euler_from_quaternion, quaternion_from_euler
from simbridge.world.floor import FloorMap
from simbridge.world.track import parse_track_csv

LEVEL = (1.0, 0.0, 0.0, 0.0)
SHORT_TRACK = parse_track_csv(
    "strip_start,0.02,0.00,0.10\nstrip_end,0.60,0.00,0.10\n"
    "strip_start,0.60,-0.05,0.10\nstrip_end,0.60,0.60,0.10\nmarker,0.60,0.75,0.20\n",
    "short",
)


def _yaw(q: tuple[float, float, float, float]) -> float:
    return euler_from_quaternion(*q)[2]


def _estimator(rate_hz: float = 50.0, frame_period_s: float = 0.2, offset_s: float = 0.0,
               until_s: float = 1.0, delay_s: float = 0.003) -> PoseEstimator:
    """Samples on a vehicle clock ``offset_s`` behind ours: the vehicle moves north at 1 m/s and
    yaws at 90 deg/s; each arrives ``delay_s`` after it is taken (plus a little jitter)."""
    est = PoseEstimator(TimingParams(), frame_period_s)
    rng = np.random.default_rng(0)
    n = round(until_s * rate_hz)
    for k in range(n + 1):
        tv = k / rate_hz
        arrival = tv + offset_s + delay_s + float(rng.uniform(0, 0.002))
        est.add_position("LOCAL_POSITION_NED", arrival,
                         PositionSample(tv, (tv, 0.0, -1.0), (1.0, 0.0, 0.0)))
        est.add_attitude("ATTITUDE", arrival,
                         AttitudeSample(tv, quaternion_from_euler(0.0, 0.0, math.radians(90) * tv)))
    return est


# -- poses at capture times -----------------------------------------------------------------


def test_pose_is_interpolated_at_the_capture_time_across_clock_offsets() -> None:
    # The vehicle's clock is 1000 s behind ours; transport delay 3 ms. A frame captured at local
    # 1000.503 s is at vehicle time ~0.5 s: 0.5 m north, yawed 45 deg.
    est = _estimator(offset_s=1000.0)
    pose = est.pose_at(1000.0 + 0.5 + 0.003)
    assert pose.position_ned_m[0] == pytest.approx(0.5, abs=0.003)
    assert math.degrees(_yaw(pose.quaternion)) == pytest.approx(45.0, abs=0.3)
    assert pose.extrapolated_s == 0.0
    assert pose.sources == ("LOCAL_POSITION_NED", "ATTITUDE")


def test_slerp_takes_the_short_way_and_stays_unit() -> None:
    qa = quaternion_from_euler(0, 0, math.radians(170))
    qb = tuple(-c for c in quaternion_from_euler(0, 0, math.radians(-170)))  # same as -170 deg
    q = slerp(qa, qb, 0.5)  # type: ignore[arg-type]
    assert abs(math.degrees(_yaw(q))) == pytest.approx(180.0, abs=1e-6)
    assert sum(c * c for c in q) == pytest.approx(1.0)


def test_pose_past_the_newest_sample_is_carried_forward_with_the_velocity() -> None:
    est = _estimator(until_s=1.0)  # newest sample at vehicle time 1.0 s
    pose = est.pose_at(1.0 + 0.003 + 0.05)
    assert pose.position_ned_m[0] == pytest.approx(1.05, abs=0.005)  # 1 m/s for 50 ms more
    assert pose.extrapolated_s == pytest.approx(0.05, abs=0.004)


def test_stale_telemetry_is_refused_naming_the_stream_and_its_age() -> None:
    est = _estimator(until_s=1.0)
    with pytest.raises(TelemetryStaleError, match=r"newest \w+ is 0\.[45]\d s older"):
        est.pose_at(1.0 + 0.5)


def test_telemetry_slower_than_the_frames_need_is_refused() -> None:
    est = _estimator(rate_hz=4.0)  # samples 0.25 s apart; frames need <= 0.1 s
    with pytest.raises(TelemetryTooSlowError, match=r"0\.250 s apart \(4\.0 Hz\).*>= 10 Hz"):
        est.pose_at(0.6)


def test_the_needed_telemetry_rate_follows_the_frame_rate() -> None:
    # 20 Hz telemetry is fine for 5 Hz frames, too slow for 30 Hz frames (one sample per frame).
    _estimator(rate_hz=20.0, frame_period_s=0.2).pose_at(0.5)
    with pytest.raises(TelemetryTooSlowError, match=">= 30 Hz"):
        _estimator(rate_hz=20.0, frame_period_s=1 / 30).pose_at(0.5)


def test_no_pose_before_two_samples_of_each_kind() -> None:
    est = PoseEstimator(TimingParams(), 0.2)
    with pytest.raises(NoTelemetryError, match="no position telemetry"):
        est.pose_at(0.0)
    est.add_position("LOCAL_POSITION_NED", 0.0, PositionSample(0.0, (0, 0, 0)))
    est.add_attitude("ATTITUDE", 0.0, AttitudeSample(0.0, LEVEL))
    with pytest.raises(NoTelemetryError, match="only one"):
        est.pose_at(0.01)


def test_a_vehicle_reboot_restarts_the_stream_and_duplicates_are_dropped() -> None:
    s: SampleStream[PositionSample] = SampleStream("LOCAL_POSITION_NED", TimingParams())
    assert s.add(10.0, PositionSample(100.0, (1, 0, 0)))
    assert not s.add(10.01, PositionSample(100.0, (1, 0, 0)))  # the same sample again
    assert s.add(11.0, PositionSample(0.5, (0, 0, 0)))  # clock jumped back: rebooted
    assert len(s) == 1 and s.resets == 1
    assert s.offset_s == pytest.approx(10.5)


def test_the_freshest_stream_answers_when_another_has_gone_quiet() -> None:
    est = _estimator(until_s=1.0)
    for k in range(60):  # ATTITUDE_QUATERNION keeps coming after ATTITUDE stopped at 1.0 s
        tv = 1.0 + k / 50
        est.add_attitude("ATTITUDE_QUATERNION", tv + 0.003, AttitudeSample(tv, LEVEL))
        est.add_position("LOCAL_POSITION_NED", tv + 0.003, PositionSample(tv, (tv, 0, -1)))
    assert est.pose_at(2.0).sources == ("LOCAL_POSITION_NED", "ATTITUDE_QUATERNION")


def test_track_placement_moves_and_turns_the_track_into_the_local_frame() -> None:
    # Track origin at local (2, 3), its north axis pointing local east (yaw 90 deg). A vehicle
    # 1 m east of the origin, heading east, is 1 m along the track's north, heading track-north.
    place = TrackPlacement((2.0, 3.0), math.radians(90), floor_down_m=0.5)
    r = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # yaw 90: body x = east
    p, r_track = place.to_track((2.0, 4.0, -0.6), r)
    np.testing.assert_allclose(p, [1.0, 0.0, -1.1], atol=1e-12)  # 1.1 m above a floor at +0.5
    np.testing.assert_allclose(r_track, np.eye(3), atol=1e-12)


# -- what is read and asked -----------------------------------------------------------------


def test_messages_become_samples() -> None:
    att = M.MAVLink_attitude_message(1500, 0.1, -0.2, 1.0, 0, 0, 0)
    q = attitude_sample(att)
    assert q is not None and q.t_s == 1.5
    np.testing.assert_allclose(euler_from_quaternion(*q.quaternion), (0.1, -0.2, 1.0), atol=1e-9)
    yaw90 = quaternion_from_euler(0, 0, math.pi / 2)
    odo = M.MAVLink_odometry_message(2_000_000, M.MAV_FRAME_LOCAL_NED, M.MAV_FRAME_BODY_FRD,
                                     1, 2, -1, yaw90, 1.0, 0, 0, 0, 0, 0, [0] * 21, [0] * 21)
    p = position_sample(odo)
    assert p is not None and p.t_s == 2.0 and p.position_ned_m == (1, 2, -1)
    assert p.velocity_ned_m_s is not None
    np.testing.assert_allclose(p.velocity_ned_m_s, (0, 1, 0), atol=1e-9)  # body forward = east
    nan_q = M.MAVLink_odometry_message(0, 1, 12, 0, 0, 0, [math.nan] * 4, 0, 0, 0, 0, 0, 0,
                                       [0] * 21, [0] * 21)
    assert attitude_sample(nan_q) is None


def test_streams_are_asked_until_fast_enough_then_left_alone() -> None:
    req = StreamRequester(RequestParams(rate_hz=50, retry_s=2.0), needed_hz=10, ardupilot=True)
    first = req.due(0.0, (1, 1), {})
    assert [(m.command, m.param1, m.param2) for m in first] == [
        (511, POSITION_ID, 20000.0), (511, ATTITUDE_ID, 20000.0)]
    assert req.due(1.0, (1, 1), {}) == []  # not before retry_s
    second = req.due(2.0, (1, 1), {POSITION_ID: 50.0, ATTITUDE_ID: 3.0})
    kinds = [m.get_type() for m in second]
    assert kinds == ["COMMAND_LONG", "REQUEST_DATA_STREAM"]  # ArduPilot: the stream group too
    assert second[1].req_stream_id == M.MAV_DATA_STREAM_EXTRA1
    assert req.due(10.0, (1, 1), {POSITION_ID: 50.0, ATTITUDE_ID: 50.0}) == []


def test_a_refused_interval_is_asked_again_at_half_the_rate_but_not_below_need() -> None:
    req = StreamRequester(RequestParams(rate_hz=50), needed_hz=20)
    req.due(0.0, (1, 1), {})
    req.on_ack(M.MAV_RESULT_TEMPORARILY_REJECTED)  # the first request: LOCAL_POSITION_NED
    req.on_ack(M.MAV_RESULT_ACCEPTED)
    assert (req.asked_hz(POSITION_ID), req.asked_hz(ATTITUDE_ID)) == (25.0, 50.0)
    for _ in range(3):
        req.due(100.0 * (_ + 1), (1, 1), {})
        req.on_ack(M.MAV_RESULT_DENIED)
    assert req.asked_hz(POSITION_ID) == 20.0


# -- the bridge against a fake link ---------------------------------------------------------


class FakeLink:
    """Hands the bridge queued messages; records what it sends, as (message, compid)."""

    name = "fake:link"

    def __init__(self) -> None:
        self.inbox: list[M.MAVLink_message] = []
        self.sent: list[tuple[M.MAVLink_message, int]] = []
        self.sysid = 0

    def poll(self) -> list[M.MAVLink_message]:
        out, self.inbox = self.inbox, []
        return out

    def send(self, msg: M.MAVLink_message, compid: int) -> None:
        self.sent.append((msg, compid))

    def set_sysid(self, sysid: int) -> None:
        self.sysid = sysid

    def receive(self, msg: M.MAVLink_message, sysid: int = 7, compid: int = 1) -> None:
        """Queue ``msg`` as if it arrived from (sysid, compid): packed, then parsed."""
        enc = M.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        dec = M.MAVLink(None)
        parsed = dec.parse_buffer(msg.pack(enc))
        assert parsed and len(parsed) == 1
        self.inbox.append(parsed[0])


class Rig:
    """A bridge following a fake vehicle (sysid 7) that hovers at 1.1 m over the line's start."""

    def __init__(self, latency_s: float = 0.05, **params: object) -> None:
        params.setdefault("origin_ne_m", (0.0, 0.0))
        self.link = FakeLink()
        self.frames: list[tuple[float, NDArray[np.uint8]]] = []
        cam = CameraParams(rate_hz=5.0, latency_s=latency_s)
        self.t = 0.0
        self.bridge = FollowBridge(
            FollowParams(**params),  # type: ignore[arg-type]
            self.link, Camera(cam, FloorMap(SHORT_TRACK)),
            lambda f, t: self.frames.append((t, f)),
            CameraComponent(cam, "http://127.0.0.1:1/stream.mjpg"),
            clock=lambda: self.t,
        )
        self.position = (0.3, 0.0, -1.1)  # over the first strip
        self.telemetry = True

    def heartbeat(self) -> None:
        self.link.receive(M.MAVLink_heartbeat_message(
            M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 4, M.MAV_STATE_ACTIVE, 3))

    def run(self, seconds: float, step_s: float = 0.005) -> None:
        """Advance the clock; the vehicle sends heartbeats at 1 Hz and telemetry at 50 Hz."""
        end = self.t + seconds
        while self.t < end - 1e-9:
            k = round(self.t / step_s)
            if k % round(1.0 / step_s) == 0:
                self.heartbeat()
            if self.telemetry and k % round(0.02 / step_s) == 0:
                ms = round(self.t * 1000)
                n, e, d = self.position
                self.link.receive(M.MAVLink_local_position_ned_message(ms, n, e, d, 0, 0, 0))
                self.link.receive(M.MAVLink_attitude_message(ms, 0, 0, 0, 0, 0, 0))
            self.bridge.step(self.t)
            self.t += step_s

    def sent_to_autopilot(self) -> list[M.MAVLink_message]:
        return [m for m, _ in self.link.sent
                if getattr(m, "target_system", None) == 7 and m.target_component == 1]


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
    rig.link.receive(M.MAVLink_command_long_message(
        7, 100, M.MAV_CMD_REQUEST_MESSAGE, 0, M.MAVLINK_MSG_ID_VIDEO_STREAM_INFORMATION,
        0, 0, 0, 0, 0, 0), sysid=7, compid=191)
    rig.run(0.01)
    replies = {m.get_type(): (m, compid) for m, compid in rig.link.sent}
    ack, ack_from = replies["COMMAND_ACK"]
    assert (ack.result, ack.target_system, ack.target_component, ack_from) == (0, 7, 191, 100)
    info, _ = replies["VIDEO_STREAM_INFORMATION"]
    assert info.uri == "http://127.0.0.1:1/stream.mjpg"


def test_bridge_only_asks_for_telemetry_and_ignores_other_clients(rig: Rig) -> None:
    # Another client's commands and setpoints (routed to the bridge's link) change nothing.
    rig.link.receive(M.MAVLink_command_long_message(7, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0,
                                                    1, 0, 0, 0, 0, 0, 0), compid=191)
    rig.link.receive(M.MAVLink_set_position_target_local_ned_message(
        0, 7, 1, 1, 0x09F8, 1, 0, -1, 0, 0, 0, 0, 0, 0, 0, 0), compid=191)
    rig.run(5.0)
    to_autopilot = rig.sent_to_autopilot()
    assert to_autopilot, "the bridge asks for its telemetry streams"
    assert {(m.get_type(), getattr(m, "command", None)) for m in to_autopilot} <= {
        ("COMMAND_LONG", M.MAV_CMD_SET_MESSAGE_INTERVAL), ("REQUEST_DATA_STREAM", None)}
    heartbeats = [m for m, c in rig.link.sent if m.get_type() == "HEARTBEAT"]
    assert 4 <= len(heartbeats) <= 6 and all(m.type == M.MAV_TYPE_CAMERA for m in heartbeats)
    assert {c for _, c in rig.link.sent} == {100}  # everything from the camera component


def test_another_camera_with_our_id_stops_the_bridge(rig: Rig) -> None:
    rig.heartbeat()
    rig.bridge.step(0.0)
    rig.link.receive(M.MAVLink_heartbeat_message(M.MAV_TYPE_CAMERA, M.MAV_AUTOPILOT_INVALID,
                                                 0, 0, 4, 3), sysid=7, compid=100)
    with pytest.raises(CameraConflictError, match="--no-video"):
        rig.bridge.step(0.01)


# -- the command line -----------------------------------------------------------------------


def _args(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser(formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    add_camera_arguments(parser)
    help_text = parser.format_help()
    assert "(default: 50.0)" in help_text and "(default: 0.05)" in help_text
    return parser.parse_args(argv)


def test_cli_exits_3_when_no_vehicle_answers() -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    args = _args("--follow", f"udpin:127.0.0.1:{port}", "--connect-timeout", "0.3",
                 "--video-port", "0")
    assert run_camera(args, threading.Event()) == EXIT_NO_VEHICLE


def test_cli_exits_2_on_a_bad_track() -> None:
    args = _args("--follow", "udpin:127.0.0.1:9", "--track", "/no/such/track.csv")
    assert run_camera(args, threading.Event()) == EXIT_CONFIG


def test_the_vehicle_closing_a_tcp_link_is_an_error_not_a_silent_loop() -> None:
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen(1)
        link = FollowLink(f"tcp:127.0.0.1:{server.getsockname()[1]}", 1)
        peer, _ = server.accept()
        peer.close()  # the vehicle goes away
        with pytest.raises(VehicleLinkLostError, match="closed the MAVLink connection"):
            for _ in range(50):
                link.poll()
        link.close()


def test_a_position_not_sent_yet_is_not_blamed_on_the_stream_rate(
        caplog: pytest.LogCaptureFixture) -> None:
    req = StreamRequester(RequestParams(retry_s=1.0), needed_hz=10)
    with caplog.at_level(logging.INFO, logger="simbridge.follow"):
        for k in range(5):  # ATTITUDE streams; LOCAL_POSITION_NED never comes (no EKF origin)
            req.due(float(k), (1, 1), {ATTITUDE_ID: 50.0})
    assert any("no local position estimate yet" in r.getMessage() for r in caplog.records)
    assert not [r for r in caplog.records if r.levelno >= logging.WARNING]
