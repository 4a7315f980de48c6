"""``simbridge serve``: the simulated vehicle in real time, as a PX4 or ArduPilot autopilot.

PX4 persona (default): sends to the offboard-API port 127.0.0.1:14540 (MAVSDK's and the
companion's ``udpin:127.0.0.1:14540``) and to a ground station on 127.0.0.1:14550 (QGC, MAVProxy
``--master udpin:0.0.0.0:14550``). ArduPilot persona: serves tcp 127.0.0.1:5760 like ArduPilot
SITL's SERIAL0. The camera is an MJPEG stream at ``http://127.0.0.1:PORT/stream.mjpg``,
advertised by a MAVLink camera component (compid 100). Ctrl-C or SIGTERM stops it cleanly.
With ``--signing-key`` every link signs what it sends and refuses every packet not signed with
that key (:mod:`simbridge.mavlink.link`). ``--link-loss`` and the other ``--link-*`` options put
the proxy's faults on every MAVLink link (:mod:`simbridge.faults.inline`).

Wiring: :func:`add_serve_arguments` fills a parser, :func:`run_serve` runs it and returns the
exit code (0 after a clean stop, 2 for a configuration error such as a taken port);
``python -m simbridge serve`` is the same as ``simbridge serve``.
"""

from __future__ import annotations

import argparse
import logging
import math
import threading
import time
from contextlib import ExitStack
from pathlib import Path

from simbridge.autopilot.autopilot import Autopilot
from simbridge.autopilot.modes import FlightMode
from simbridge.autopilot.physics_rate import CaptureSteps
from simbridge.autopilot.rules import AutopilotError, AutopilotRules
from simbridge.cli.autopilot_faults import add_autopilot_fault_arguments, fault_injection
from simbridge.cli.link_fault_options import add_link_fault_arguments, link_faults_from
from simbridge.cli.options import (
    add_camera_rate_argument,
    add_camera_size_argument,
    add_condition_argument,
    add_duration_argument,
    add_floor_image_arguments,
    add_signing_argument,
    add_track_arguments,
    add_video_arguments,
    chosen_floor,
    chosen_track,
    connection_arg,
    mavlink_id_arg,
    open_video,
    parse_camera_size,
    stop_on_signals,
    usage_type,
)
from simbridge.eval.conditions import camera_and_floor
from simbridge.faults.endpoints import EndpointError
from simbridge.faults.inline import InlineFaults
from simbridge.faults.link_faults import LinkFaults
from simbridge.mavlink.ardupilot import ardupilot_persona
from simbridge.mavlink.camera_component import CameraComponent
from simbridge.mavlink.estimator_boot import ARDUPILOT_TEXTS, EstimatorBoot
from simbridge.mavlink.geo import parse_home
from simbridge.mavlink.link import LinkOpenError, MavlinkLink
from simbridge.mavlink.persona import Persona
from simbridge.mavlink.px4 import px4_persona
from simbridge.mavlink.server import MavlinkServer
from simbridge.realtime.loop import RealtimeLoop
from simbridge.realtime.truth import TruthRecorder
from simbridge.realtime.video import MjpegServer, VideoError
from simbridge.sensors.camera import Camera, CameraParams, RenderError
from simbridge.sensors.camera_faults import CameraFaultStage, add_camera_fault_argument
from simbridge.vehicle.controller_params import CONTROLLER_PRESETS, ControllerError
from simbridge.world.floor import FloorError, FloorMap
from simbridge.world.track import TrackError

log = logging.getLogger(__name__)

PX4_OFFBOARD_CONN = "udpout:127.0.0.1:14540"  # PX4 SITL instance 0, offboard API link
PX4_GCS_CONN = "udpout:127.0.0.1:14550"  # PX4 SITL GCS link
ARDUPILOT_PORT = 5760  # ArduPilot SITL SERIAL0


def add_serve_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``simbridge serve`` (help texts leave defaults to the formatter)."""
    g = parser.add_argument_group("MAVLink")
    g.add_argument("--persona", choices=("px4", "ardupilot"), default="px4",
                   help="which autopilot to impersonate")
    # "%(default).0s" prints nothing: it stops the defaults formatter adding "(default: None)".
    g.add_argument("--mavlink", metavar="CONN", action="append", default=None, type=connection_arg,
                   help="a pymavlink connection with offboard-API stream rates; repeatable "
                   f"(default: px4 {PX4_OFFBOARD_CONN}, ardupilot tcpin:BIND:{ARDUPILOT_PORT})"
                   "%(default).0s")
    g.add_argument("--gcs", metavar="CONN", action="append", default=None, type=connection_arg,
                   help="a ground-station connection (PX4 'normal' stream rates); repeatable "
                   f"(default: px4 {PX4_GCS_CONN}, ardupilot none)%(default).0s")
    g.add_argument("--no-gcs", action="store_true", help="no default ground-station link")
    g.add_argument("--bind", metavar="HOST", default="127.0.0.1",
                   help="local address of listening sockets, udpout sources and the video server")
    g.add_argument("--sysid", type=mavlink_id_arg, default=1,
                   help="MAVLink system id of the vehicle")
    add_signing_argument(g, "every packet that is not signed with it, on every link "
                         "(commands, setpoints, parameters, heartbeats alike)")
    g.add_argument("--home", metavar="LAT,LON,ALT", type=usage_type(parse_home),
                   default="47.397742,8.545594,488.0",
                   help="where local (0, 0, 0) is, degrees and metres AMSL (PX4 SITL's home)")
    g.add_argument("--param", metavar="NAME=VALUE", action="append", default=[],
                   help="set an autopilot parameter at boot, as a parameter file does (e.g. "
                   "PLD_BTOUT=1 or PLND_ENABLED=1); repeatable%(default).0s")
    g.add_argument("--stream-rate", metavar="HZ", type=float, default=0.0,
                   help="ardupilot: initial rate of every telemetry stream (ArduCopter's SRx_* "
                   "default is 0: nothing but HEARTBEAT until a client asks)")

    g = parser.add_argument_group(
        "link faults (on every MAVLink link, each direction on its own; default: none)")
    add_link_fault_arguments(g, "link-", "simbridge serve starts")

    g = parser.add_argument_group("vehicle")
    g.add_argument("--controller", choices=CONTROLLER_PRESETS, default="simulink",
                   help="position controller: the competition's Minidrone gains, or PX4's")
    g.add_argument("--physics-rate", metavar="HZ", type=int, default=200,
                   help="physics and control steps per second (a multiple of 200)")
    g.add_argument("--takeoff-alt", metavar="M", type=float, default=1.1,
                   help="take-off altitude above the floor (PX4 MIS_TAKEOFF_ALT; the mission's "
                   "z_H of the authors' model)")
    g.add_argument("--offboard-loss-timeout", metavar="S", type=float, default=1.0,
                   help="px4: setpoint silence before the failsafe (COM_OF_LOSS_T)")
    g.add_argument("--offboard-loss-action", choices=("hold", "land"), default="hold",
                   help="px4: failsafe on setpoint loss (COM_OBL_RC_ACT 0 hold / 4 land)")
    g.add_argument("--seed", type=int, default=0, help="seed of every random choice")
    g.add_argument("--ready-delay", metavar="S", type=float, default=0.0,
                   help="no position estimate for S seconds after a client's first message, as "
                   "a cold SITL: no LOCAL_POSITION_NED or home; ardupilot: EKF_STATUS_REPORT not "
                   "OK, EKF3's STATUSTEXTs, origin set at S/2 (docs/mavlink.md, 'Waiting for "
                   "the estimator')")

    g = parser.add_argument_group("world and camera")
    add_track_arguments(g)
    add_camera_rate_argument(g)
    add_camera_size_argument(g)
    add_condition_argument(g)
    add_floor_image_arguments(g)
    add_video_arguments(g)
    g.add_argument("--no-video", action="store_true",
                   help="no camera, no video server, no camera component")
    add_camera_fault_argument(parser.add_argument_group("camera faults"))
    parser.add_argument("--truth-out", metavar="PATH", type=Path, default=None,
                        help="write the true flight (position at 20 Hz, armed, on the ground, "
                        "mode changes) as JSON to PATH when serve stops%(default).0s")
    parser.add_argument("--metrics-json", metavar="PATH", type=Path, default=None,
                        help="write the flight's metrics, judged on the truth as a lockstep "
                        "flight is (landing and path error, mission time), as JSON to PATH "
                        "when serve stops; they are logged at touch-down too%(default).0s")
    add_autopilot_fault_arguments(parser)
    add_duration_argument(parser)


def _rules(args: argparse.Namespace) -> AutopilotRules:
    overrides: dict[str, object] = {"takeoff_altitude_m": args.takeoff_alt}
    if args.persona == "ardupilot":
        return AutopilotRules.ardupilot(**overrides)
    overrides["offboard_loss_timeout_s"] = args.offboard_loss_timeout
    overrides["offboard_loss_action"] = (
        FlightMode.LAND if args.offboard_loss_action == "land" else FlightMode.HOLD
    )
    return AutopilotRules.px4(**overrides)


def _connections(args: argparse.Namespace) -> list[tuple[str, str]]:
    """(connection string, stream profile) of every link."""
    if args.mavlink:
        onboard = list(args.mavlink)
    elif args.persona == "px4":
        onboard = [PX4_OFFBOARD_CONN]
    else:
        onboard = [f"tcpin:{args.bind}:{ARDUPILOT_PORT}"]
    if args.gcs:
        gcs = list(args.gcs)
    elif args.persona == "px4" and not args.no_gcs:
        gcs = [PX4_GCS_CONN]
    else:
        gcs = []
    return [(c, "onboard") for c in onboard] + [(c, "gcs") for c in gcs]


_CONFIG_ERRORS = (TrackError, FloorError, RenderError, ControllerError, AutopilotError,
                  LinkOpenError, VideoError, EndpointError, ValueError)


def run_serve(args: argparse.Namespace, stop: threading.Event | None = None) -> int:
    """Run the vehicle until stopped; 0 on a clean stop, 2 on a configuration error."""
    stop = stop if stop is not None else threading.Event()
    with ExitStack() as stack:
        try:
            loop = _build(args, stack)
        except _CONFIG_ERRORS as exc:
            log.error("simbridge serve: %s", exc)
            return 2
        with stop_on_signals(stop):
            stats = loop.run(stop, args.duration)
        truth = loop.truth
        assert truth is not None  # serve always keeps one
        truth.frames = stats.frames
        if args.truth_out is not None:
            truth.write(args.truth_out)
        if args.metrics_json is not None:
            truth.write_metrics(args.metrics_json)
        log.info("stopped after %.1f s: %d steps, %d frames, %d messages served",
                 stats.wall_s, stats.steps, stats.frames, stats.messages)
    return 0


def _build(args: argparse.Namespace, stack: ExitStack) -> RealtimeLoop:
    for option, given in (("--camera-fault", args.camera_fault), ("--condition", args.condition),
                          ("--floor-image", args.floor_image)):
        if given and args.no_video:
            raise ValueError(f"{option} needs the camera: drop --no-video")
    for option, path in (("--truth-out", args.truth_out), ("--metrics-json", args.metrics_json)):
        if path is not None and not path.parent.is_dir():
            raise ValueError(f"{option} {path}: no folder {path.parent}")
    track = chosen_track(args)
    ap = Autopilot(_rules(args), args.controller, physics_rate_hz=args.physics_rate,
                   seed=args.seed)
    camera: Camera | None = None
    video: MjpegServer | None = None
    component: CameraComponent | None = None
    if not args.no_video:
        w, h = parse_camera_size(args.camera_size)
        cam_params, floor_params = camera_and_floor(
            CameraParams(width_px=w, height_px=h, rate_hz=args.camera_rate, seed=args.seed),
            chosen_floor(args, args.seed), args.condition)
        camera = Camera(cam_params, FloorMap(track, floor_params))
        CaptureSteps(cam_params.rate_hz, ap.physics_rate_hz)  # fail early on too fast a rate
        video = open_video(args)
        stack.callback(video.close)
        video.start()
        component = CameraComponent(cam_params, video.stream_url, args.sysid)
    persona: Persona
    if args.persona == "ardupilot":
        persona = ardupilot_persona(ap, args.home, args.sysid, time.time(), args.stream_rate)
    else:
        persona = px4_persona(ap, args.home, args.sysid, time.time())
    faults = link_faults_from(args, "link-")
    persona.faults = fault_injection(args, persona.stack)
    for item in args.param:
        name, sep, value = item.partition("=")
        try:
            number = float(value)
        except ValueError:
            number = math.nan
        if not sep or not math.isfinite(number):
            raise ValueError(f"--param {item!r}: give NAME=VALUE with a number")
        persona.params.set_value(name.strip(), number)
        log.info("parameter %s = %g", name.strip(), number)
    persona.boot = EstimatorBoot(args.ready_delay,
                                 ARDUPILOT_TEXTS if args.persona == "ardupilot" else ())
    links = []
    for link_id, (conn, profile) in enumerate(_connections(args)):
        inline = None
        if faults != LinkFaults():
            inline = InlineFaults(conn, faults, f"{args.seed}:{link_id}")
            stack.callback(inline.close)
            log.info("link faults on %s: %s", conn, faults)
        link = MavlinkLink(inline.link_conn if inline else conn, args.sysid, args.bind, profile,
                           signing_key=args.signing_key, link_id=link_id)
        stack.callback(link.close)
        links.append(link)
        if inline is not None:
            inline.start()
    server = MavlinkServer(persona, links, component)
    log.info("simbridge %s vehicle on track %r; MAVLink on %s%s", persona.name, track.name,
             ", ".join(link.name for link in links),
             f"; camera at {video.stream_url}" if video is not None else "")
    truth = TruthRecorder(ap, track)
    camera_faults = CameraFaultStage(args.camera_fault, args.seed) if args.camera_fault else None
    return RealtimeLoop(ap, server, camera, video.publish_rgb if video is not None else None,
                        truth=truth, camera_faults=camera_faults,
                        stream_gate=video.set_connected if video is not None else None)
