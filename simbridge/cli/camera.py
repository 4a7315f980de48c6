"""``simbridge camera --follow CONN``: the downward camera for someone else's vehicle.

It connects to a running vehicle (ArduPilot or PX4 SITL, or ``simbridge serve --no-video``) on
a spare MAVLink port, asks it for LOCAL_POSITION_NED and ATTITUDE, renders the track under the
vehicle from the pose at each frame's capture time, serves the frames as MJPEG over HTTP (the
same stream ``simbridge serve`` has) and announces them on that link as the MAVLink camera
component. It never commands the vehicle. Ctrl-C or SIGTERM stops it.

Exit codes: 0 stopped (signal or ``--duration``), 2 configuration error (bad option, track,
taken port, another camera with our component id), 3 no autopilot heartbeat within
``--connect-timeout``, 4 the vehicle closed or broke the connection.

Wiring: :func:`add_camera_arguments` fills a parser, :func:`run_camera` runs it and returns the
exit code; ``python -m simbridge camera`` is the same as ``simbridge camera``.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import logging
import math
import threading
import time
from contextlib import ExitStack
from pathlib import Path

from simbridge.cli.options import (
    add_camera_size_argument,
    add_duration_argument,
    add_signing_argument,
    add_track_arguments,
    add_video_arguments,
    chosen_track,
    connection_arg,
    finite_arg,
    mavlink_id_arg,
    north_east_arg,
    open_video,
    parse_camera_size,
    positive_arg,
    stop_on_signals,
)
from simbridge.follow.bridge import (
    CameraConflictError,
    FollowBridge,
    FollowParams,
    NoVehicleError,
    VehicleLinkLostError,
)
from simbridge.follow.pose import TimingParams
from simbridge.follow.telemetry import RequestParams
from simbridge.follow.truth import TruthParams
from simbridge.mavlink.camera_component import CameraComponent
from simbridge.mavlink.link import LinkOpenError, MavlinkLink
from simbridge.realtime.video import VideoError
from simbridge.sensors.camera import Camera, CameraParams, RenderError
from simbridge.world.floor import FloorError, FloorMap, FloorParams, TextureKind
from simbridge.world.track import TrackError

log = logging.getLogger(__name__)

EXIT_OK, EXIT_CONFIG, EXIT_NO_VEHICLE, EXIT_LINK_LOST = 0, 2, 3, 4
DEFAULT_LATENCY_S = 0.05  # > one 50 Hz telemetry period + transport: frames are interpolated
_TEXTURES: tuple[TextureKind, ...] = ("plain", "checker", "noise")


def add_camera_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``simbridge camera`` (use ArgumentDefaultsHelpFormatter)."""
    t, r = TimingParams(), RequestParams()
    g = parser.add_argument_group("the vehicle's MAVLink link (read-only: nothing is commanded)")
    g.add_argument("--follow", metavar="CONN", required=True, type=connection_arg,
                   help="pymavlink connection string of a spare port of the vehicle, e.g. "
                   "tcp:127.0.0.1:5762 (ArduPilot SITL SERIAL1), udpin:127.0.0.1:14550 (PX4 "
                   "SITL GCS link, no ground station on it), udpin:127.0.0.1:14030 (PX4 SITL "
                   "camera link)%(default).0s")
    g.add_argument("--telemetry-rate", metavar="HZ", type=positive_arg, default=r.rate_hz,
                   help="rate asked for LOCAL_POSITION_NED and ATTITUDE (SET_MESSAGE_INTERVAL; "
                   "REQUEST_DATA_STREAM too for ArduPilot)")
    g.add_argument("--truth-wait", metavar="S", type=finite_arg, default=TruthParams().wait_s,
                   help="render from the simulator's ground truth (PX4 SIH HIL_STATE_QUATERNION, "
                   "ArduPilot SITL SIM_STATE), from the estimate only if none comes within S "
                   "seconds; 0: the estimate, never asking")
    g.add_argument("--sysid", type=mavlink_id_arg, default=None,
                   help="system id of the camera component (default: the vehicle's)"
                   "%(default).0s")
    g.add_argument("--compid", type=mavlink_id_arg, default=100,
                   help="component id of the camera (100..105)")
    g.add_argument("--connect-timeout", metavar="S", type=positive_arg, default=30.0,
                   help="give up when no autopilot HEARTBEAT arrives within this time")
    g.add_argument("--bind", metavar="HOST", default="127.0.0.1",
                   help="local address of the video server (and of a udpout link's socket)")
    add_signing_argument(g, "every packet from the vehicle that is not signed with it")

    g = parser.add_argument_group("the track in the vehicle's local frame")
    add_track_arguments(g)
    g.add_argument("--offset", metavar="N,E", type=north_east_arg, default=None,
                   help="local NED north,east (m) of the track's origin (default: the "
                   "vehicle's position when the bridge starts)%(default).0s")
    g.add_argument("--yaw", metavar="DEG", type=finite_arg, default=0.0,
                   help="the track's north axis, degrees clockwise from local north")
    g.add_argument("--floor-down", metavar="M", type=finite_arg, default=0.0,
                   help="local down coordinate of the floor (0: the local origin's height, "
                   "where PX4 and ArduPilot start their estimate on the ground)")

    g = parser.add_argument_group("camera and timing")
    g.add_argument("--camera-rate", metavar="HZ", type=positive_arg, default=5.0,
                   help="frames per second (the paper's T_IPS = 0.2 s)")
    g.add_argument("--camera-latency", metavar="S", type=finite_arg, default=DEFAULT_LATENCY_S,
                   help="capture-to-delivery delay; each frame shows the pose at its capture "
                   "time (0: delivered at once, from the newest pose carried forward)")
    add_camera_size_argument(g)
    g.add_argument("--fov", metavar="DEG", type=finite_arg, default=45.0,
                   help="vertical field of view (the competition world's 45 deg)")
    g.add_argument("--texture", choices=_TEXTURES, default="plain", help="floor texture")
    g.add_argument("--seed", type=int, default=0, help="seed of the floor texture and noise")
    g.add_argument("--max-gap", metavar="S", type=finite_arg, default=t.max_gap_s,
                   help="longest telemetry gap a frame may be interpolated across (also at "
                   "most one frame period); wider: telemetry too slow, frames withheld")
    g.add_argument("--max-extrapolation", metavar="S", type=finite_arg,
                   default=t.max_extrapolation_s,
                   help="how far past the newest sample a pose may be carried forward; "
                   "further: telemetry stale, frames withheld")
    add_video_arguments(g)
    parser.add_argument("--metrics-json", metavar="PATH", type=Path, default=None,
                        help="write where the vehicle touched down and its landing error from "
                        "the marker's centre, judged on the pose frames are rendered from (the "
                        "simulator's truth when offered), as JSON to PATH when the bridge "
                        "stops%(default).0s")
    add_duration_argument(parser)


def run_camera(args: argparse.Namespace, stop: threading.Event | None = None) -> int:
    """Run the bridge until stopped; returns the exit code (see the module docstring)."""
    stop = stop if stop is not None else threading.Event()
    try:
        with ExitStack() as stack:
            if args.metrics_json is not None and not args.metrics_json.parent.is_dir():
                raise ValueError(f"--metrics-json {args.metrics_json}: no such folder")
            bridge = _build(args, stack)
            with stop_on_signals(stop):
                stats = bridge.run(stop, args.duration, args.connect_timeout)
            log.info("stopped: %d frames served (%d interpolated), %d withheld, %d camera "
                     "requests answered", stats.frames_served, stats.frames_interpolated,
                     stats.frames_withheld, stats.camera_requests)
            if args.metrics_json is not None:
                args.metrics_json.write_text(json.dumps(bridge.landing.as_dict()) + "\n")
    except (TrackError, FloorError, RenderError, LinkOpenError, VideoError, CameraConflictError,
            ValueError) as exc:
        log.error("simbridge camera: %s", exc)
        return EXIT_CONFIG
    except NoVehicleError as exc:
        log.error("simbridge camera: %s", exc)
        return EXIT_NO_VEHICLE
    except VehicleLinkLostError as exc:
        log.error("simbridge camera: %s; restart the bridge when the vehicle is back", exc)
        return EXIT_LINK_LOST
    return EXIT_OK


def _build(args: argparse.Namespace, stack: ExitStack) -> FollowBridge:
    track = chosen_track(args)
    w, h = parse_camera_size(args.camera_size)
    cam_params = CameraParams(width_px=w, height_px=h, fov_rad=math.radians(args.fov),
                              rate_hz=args.camera_rate, latency_s=args.camera_latency,
                              seed=args.seed)
    camera = Camera(cam_params, FloorMap(track, FloorParams(texture=args.texture,
                                                            seed=args.seed)))
    params = FollowParams(
        timing=TimingParams(max_gap_s=args.max_gap, max_extrapolation_s=args.max_extrapolation),
        requests=RequestParams(rate_hz=args.telemetry_rate),
        truth=TruthParams(wait_s=args.truth_wait, rate_hz=args.telemetry_rate),
        origin_ne_m=args.offset, yaw_rad=math.radians(args.yaw), floor_down_m=args.floor_down,
        compid=args.compid, sysid=args.sysid,
    )
    video = open_video(args)
    stack.callback(video.close)
    video.start()
    link = _open_link(args.follow, args.sysid or 1, args.bind, args.connect_timeout,
                      args.signing_key)
    stack.callback(link.close)
    component = CameraComponent(cam_params, video.stream_url, args.sysid or 1)
    log.info("simbridge camera: track %r, %dx%d at %g Hz (latency %g s) on %s; waiting for the "
             "vehicle on %s", track.name, w, h, cam_params.rate_hz, cam_params.latency_s,
             video.stream_url, args.follow)
    return FollowBridge(params, link, camera, video.publish_rgb, component)


def _open_link(conn: str, sysid: int, bind: str, timeout_s: float,
               signing_key: bytes | None) -> MavlinkLink:
    """Open the link; a ``tcp:`` one is retried until ``timeout_s`` (ArduPilot SITL opens its
    SERIAL1/2 ports only once it has booted, so the bridge may be started first)."""
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            with contextlib.redirect_stdout(io.StringIO()):  # pymavlink prints its retries
                return MavlinkLink(conn, sysid, bind, "onboard",
                                   tcp_lost_error=VehicleLinkLostError, signing_key=signing_key)
        except LinkOpenError as exc:
            if not conn.startswith("tcp:") or time.monotonic() >= deadline:
                if conn.startswith("tcp:"):
                    raise NoVehicleError(f"{conn} accepted no connection within {timeout_s:.0f} "
                                         "s: is the vehicle running, and is the port right "
                                         "(ArduPilot SITL: 5760, 5762, 5763)?") from exc
                raise
            log.info("waiting for %s to accept a connection (%s)", conn, exc)
            time.sleep(1.0)

