"""The downward camera as a MAVLink camera component (camera protocol v2), compid 100.

It sends HEARTBEAT (type CAMERA, autopilot INVALID) at 1 Hz and answers, to commands addressed
to it (or broadcast camera requests): REQUEST_MESSAGE for CAMERA_INFORMATION (259, flag
HAS_VIDEO_STREAM), CAMERA_SETTINGS (260), CAMERA_CAPTURE_STATUS (262), VIDEO_STREAM_INFORMATION
(269) and VIDEO_STREAM_STATUS (270), and the legacy REQUEST_CAMERA_INFORMATION (521),
REQUEST_CAMERA_SETTINGS (522), REQUEST_CAMERA_CAPTURE_STATUS (527),
REQUEST_VIDEO_STREAM_INFORMATION (2504) and REQUEST_VIDEO_STREAM_STATUS (2505). Streaming is
always on, so VIDEO_START/STOP_STREAMING and SET_CAMERA_MODE (video) are accepted; anything
else is UNSUPPORTED. VIDEO_STREAM_INFORMATION also follows every CAMERA_INFORMATION unasked, so
a client that polls for streams slowly (MAVSDK: every 20 s) has the uri at discovery.

The stream is MJPEG over HTTP (:mod:`simbridge.realtime.video`). MAVLink has no MJPEG stream type;
the ``http://.../stream.mjpg`` uri is what clients (cv2.VideoCapture, a browser) open, and the type
field says TCP_MPEG, the nearest: an MPEG-family stream over TCP.
"""

from __future__ import annotations

import logging
import math

from pymavlink.dialects.v20 import all as mavlink2

from simbridge.autopilot.modes import CommandResult
from simbridge.mavlink.messages import Message, Reply, time_boot_ms
from simbridge.sensors.camera import CameraParams

M = mavlink2
log = logging.getLogger(__name__)

CAMERA_COMPID = M.MAV_COMP_ID_CAMERA  # 100
SENSOR_WIDTH_MM = 3.6  # a 1/4" sensor; only the focal length / sensor ratio means anything
STREAM_ID = 1


# Broadcast (target_component 0) commands the camera answers instead of the autopilot.
CAMERA_REQUESTS = frozenset({
    M.MAVLINK_MSG_ID_CAMERA_INFORMATION, M.MAVLINK_MSG_ID_CAMERA_SETTINGS,
    M.MAVLINK_MSG_ID_CAMERA_CAPTURE_STATUS, M.MAVLINK_MSG_ID_VIDEO_STREAM_INFORMATION,
    M.MAVLINK_MSG_ID_VIDEO_STREAM_STATUS,
})
LEGACY = {
    M.MAV_CMD_REQUEST_CAMERA_INFORMATION: M.MAVLINK_MSG_ID_CAMERA_INFORMATION,
    M.MAV_CMD_REQUEST_CAMERA_SETTINGS: M.MAVLINK_MSG_ID_CAMERA_SETTINGS,
    M.MAV_CMD_REQUEST_CAMERA_CAPTURE_STATUS: M.MAVLINK_MSG_ID_CAMERA_CAPTURE_STATUS,
    M.MAV_CMD_REQUEST_VIDEO_STREAM_INFORMATION: M.MAVLINK_MSG_ID_VIDEO_STREAM_INFORMATION,
    M.MAV_CMD_REQUEST_VIDEO_STREAM_STATUS: M.MAVLINK_MSG_ID_VIDEO_STREAM_STATUS,
}
_ALWAYS_OK = frozenset({
    M.MAV_CMD_VIDEO_START_STREAMING, M.MAV_CMD_VIDEO_STOP_STREAMING, M.MAV_CMD_SET_CAMERA_MODE,
})


def is_camera_command(msg: Message) -> bool:
    """Whether a broadcast COMMAND_LONG/INT is a camera request (the camera answers it)."""
    cmd = int(msg.command)
    if cmd == M.MAV_CMD_REQUEST_MESSAGE:
        return round(float(msg.param1)) in CAMERA_REQUESTS
    return cmd in LEGACY


def _name(text: str, size: int = 32) -> list[int]:
    raw = text.encode("ascii")[:size]
    return list(raw.ljust(size, b"\x00"))


class CameraComponent:
    """See the module docstring."""

    compid = CAMERA_COMPID

    def __init__(self, params: CameraParams, stream_url: str, sysid: int = 1) -> None:
        self.params = params
        self.stream_url = stream_url
        self.sysid = sysid

    def heartbeat(self) -> mavlink2.MAVLink_heartbeat_message:
        return M.MAVLink_heartbeat_message(
            M.MAV_TYPE_CAMERA, M.MAV_AUTOPILOT_INVALID, 0, 0, M.MAV_STATE_ACTIVE, 3
        )

    @property
    def hfov_deg(self) -> float:
        k = self.params.intrinsics()
        return math.degrees(2.0 * math.atan(self.params.width_px / 2.0 / k.fx))

    def message(self, msg_id: int, t_s: float) -> Message | None:
        p = self.params
        if msg_id == M.MAVLINK_MSG_ID_CAMERA_INFORMATION:
            mm_per_px = SENSOR_WIDTH_MM / p.width_px
            return M.MAVLink_camera_information_message(
                time_boot_ms(t_s), _name("simbridge"), _name("Mambo downward (simulated)"), 0,
                p.intrinsics().fx * mm_per_px, SENSOR_WIDTH_MM, p.height_px * mm_per_px,
                p.width_px, p.height_px, 0, M.CAMERA_CAP_FLAGS_HAS_VIDEO_STREAM, 0, b"",
            )
        if msg_id == M.MAVLINK_MSG_ID_VIDEO_STREAM_INFORMATION:
            return M.MAVLink_video_stream_information_message(
                STREAM_ID, 1, M.VIDEO_STREAM_TYPE_TCP_MPEG, M.VIDEO_STREAM_STATUS_FLAGS_RUNNING,
                p.rate_hz, p.width_px, p.height_px, 0, 0, round(self.hfov_deg),
                b"downward", self.stream_url.encode("ascii"),
            )
        if msg_id == M.MAVLINK_MSG_ID_VIDEO_STREAM_STATUS:
            return M.MAVLink_video_stream_status_message(
                STREAM_ID, M.VIDEO_STREAM_STATUS_FLAGS_RUNNING, p.rate_hz, p.width_px,
                p.height_px, 0, 0, round(self.hfov_deg),
            )
        if msg_id == M.MAVLINK_MSG_ID_CAMERA_SETTINGS:
            return M.MAVLink_camera_settings_message(time_boot_ms(t_s), M.CAMERA_MODE_VIDEO,
                                                     math.nan, math.nan)
        if msg_id == M.MAVLINK_MSG_ID_CAMERA_CAPTURE_STATUS:
            return M.MAVLink_camera_capture_status_message(time_boot_ms(t_s), 0, 0, 0.0, 0,
                                                           0.0, 0)
        return None

    def handle(self, t_s: float, msg: Message, reply: Reply) -> None:
        """Serve one message routed to the camera (only commands matter to it)."""
        if msg.get_type() not in ("COMMAND_LONG", "COMMAND_INT"):
            return
        cmd = int(msg.command)
        follow: list[Message] = []
        if cmd == M.MAV_CMD_REQUEST_MESSAGE or cmd in LEGACY:
            msg_id = round(float(msg.param1)) if cmd == M.MAV_CMD_REQUEST_MESSAGE else LEGACY[cmd]
            m = self.message(msg_id, t_s)
            code = CommandResult.UNSUPPORTED if m is None else CommandResult.ACCEPTED
            follow = [] if m is None else [m]
            if msg_id == M.MAVLINK_MSG_ID_CAMERA_INFORMATION:
                # Volunteer the stream with the camera's identity: MAVSDK polls for
                # VIDEO_STREAM_INFORMATION only every 20 s, QGC right away; both take it.
                follow.append(self.message(M.MAVLINK_MSG_ID_VIDEO_STREAM_INFORMATION, t_s))
        elif cmd in _ALWAYS_OK:
            code = CommandResult.ACCEPTED
        else:
            code = CommandResult.UNSUPPORTED
            log.info("camera: command %d unsupported", cmd)
        reply(M.MAVLink_command_ack_message(cmd, code, 0, 0, msg.get_srcSystem(),
                                            msg.get_srcComponent()))
        for m in follow:
            reply(m)
