"""The ``companion`` command: ``companion run`` flies the line-following mission over MAVLink
and records it; ``companion config`` prints its configuration as a TOML file for ``--config``
(companion/config/); ``companion replay LOG`` re-runs the core on a recorded flight and checks
that every decision comes out the same.

A flight log is a folder (``--log DIR``, default ``flight-YYYYmmdd-HHMMSS`` in the current
directory, ``--no-log`` for none) with ``flight.mcap`` (frames, IPS results, decisions,
parameters; companion/flightlog/README.md) and ``mavlink.tlog`` (every MAVLink packet sent and
received, for mavlogdump.py and MAVExplorer; pymavlink driver only: MAVSDK's traffic is not
captured).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import os
import signal
import sys
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING

from companion import __version__
from companion.config import DEFAULT_CONNECT, CompanionConfig, ConfigError, to_toml
from companion.config.options import (
    add_config_arguments,
    add_shorthand_arguments,
    config_from_args,
)
from companion.core.params import DEFAULT_PRESET
from companion.view.views import add_view_arguments
from redline_mavlink.hosts import listens_everywhere, wildcard_warning
from redline_mavlink.signing import KEY_ENV, signing_key_arg

if TYPE_CHECKING:
    from companion.adapters.vehicle_link import VehicleLink
    from companion.clock import Clock
    from companion.flightlog import FlightRecorder, TlogWriter

__all__ = ["DEFAULT_CONNECT", "build_parser", "main"]

_PRESET_HELP = ("companion parameters: 'paper' (Table I), 'authors' (their Simulink model), "
                "'redline' (the paper plus Redline's tracker), 'hough' (the peer baseline: a "
                "common open-source follower); default: the --config file's preset key, else "
                f"{DEFAULT_PRESET}")

_CONFIG_HELP = f"""\
configuration (companion config prints it; docs/design.md, 'The configuration file'):
  a preset (--preset, else the file's  preset = "..."  key, else {DEFAULT_PRESET})
  < --config FILE.toml  (sections [ips], [planner], ..., [runtime], [link], [pymavlink])
  < --connect, --max-time, ... (each sets the key its help names)
  < --set KEY=VALUE, in order
"""

_RUN_EPILOG = """\
connections (--connect):
  udpin:127.0.0.1:14540    PX4 SITL or simbridge (PX4 persona): listen where PX4 sends
  udpin:0.0.0.0:14540      the same from another machine (every interface: warns)
  tcp:127.0.0.1:5760       ArduPilot SITL or simbridge --persona ardupilot (SERIAL0)
  /dev/ttyAMA0,921600      a flight controller's TELEM port (serial device,baud)
  udpout:H:P, tcpin:H:P    the other pymavlink forms; MAVSDK URLs (udpin://...) with mavsdk

cameras (--camera):
  0 or /dev/video0         a V4L2 device
  http://H:P/stream.mjpg   an MJPEG (or rtsp://) stream; a video file plays in real time
  (none)                   ask the vehicle's MAVLink camera (compid 100..105) for its stream

""" + _CONFIG_HELP + """
exit codes:
"""


def add_run_arguments(p: argparse.ArgumentParser) -> None:
    add_config_arguments(p, _PRESET_HELP)
    add_shorthand_arguments(p)
    # A string default goes through the type too: $REDLINE_SIGNING_KEY is checked like the
    # option; "%(default).0s" keeps it out of the help.
    p.add_argument("--signing-key", type=signing_key_arg, default=os.environ.get(KEY_ENV) or None,
                   metavar="FILE",
                   help="sign every MAVLink 2 packet with the 32-byte secret in FILE (exactly 32 "
                        "raw bytes, or 64 hex digits, e.g. from `openssl rand -hex 32`) and "
                        "ignore the vehicle's unsigned or wrongly signed packets; the vehicle "
                        f"must use the same key. Default: ${KEY_ENV}, a FILE or the 64 hex "
                        "digits themselves; pymavlink driver only; never in a configuration "
                        "file%(default).0s")
    p.add_argument("--log", type=Path, metavar="DIR",
                   help="write the flight log to DIR: flight.mcap (frames, IPS results, "
                        "decisions, parameters) and mavlink.tlog (default: "
                        "flight-YYYYmmdd-HHMMSS in the current directory)")
    p.add_argument("--no-log", action="store_true", help="do not write a flight log")
    p.add_argument("--summary-json", type=Path, metavar="PATH",
                   help="also write the outcome (exit code, touch-down, stream statistics) "
                        "as JSON to PATH")
    add_view_arguments(p)


def build_parser() -> argparse.ArgumentParser:
    from companion.runtime.outcome import EXIT_CODES_HELP

    parser = argparse.ArgumentParser(
        prog="companion",
        description="Vision-based red-line follower for multirotors (ICUAS 2021 algorithm), "
                    "running on a companion computer beside PX4 or ArduPilot.")
    parser.add_argument("--version", action="version", version=f"companion {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    run = sub.add_parser(
        "run", help="fly the mission: take off, follow the line, land on the marker",
        description="Connect to the autopilot, take off, follow the red line with the "
                    "downward camera, centre on the end marker, land, disarm and exit.",
        epilog=_RUN_EPILOG + "\n".join("  " + line for line in EXIT_CODES_HELP.splitlines()),
        formatter_class=_Formatter)
    add_run_arguments(run)
    run.add_argument("-v", "--verbose", action="store_true", help="log debug messages")
    conf = sub.add_parser(
        "config", help="print the configuration as TOML, ready to edit and give to --config",
        description="Print every parameter `companion run` would fly with these options, as a "
                    "TOML file: `companion run --config FILE` flies the same.",
        epilog=_CONFIG_HELP, formatter_class=_Formatter)
    add_config_arguments(conf, _PRESET_HELP)
    add_shorthand_arguments(conf)
    from companion.replay import REPLAY_EPILOG, add_replay_arguments

    rep = sub.add_parser(
        "replay", help="replay a flight log through the companion core and compare decisions",
        description="Feed a recorded flight's frames and telemetry, call by call, to a fresh "
                    "companion core and check that every IPS result and decision is identical "
                    "to the recorded one; with --preset/--config/--set, report how other "
                    "parameters judge the same frames.",
        epilog=REPLAY_EPILOG, formatter_class=_Formatter)
    add_replay_arguments(rep)
    rep.add_argument("-v", "--verbose", action="store_true", help="log debug messages")
    return parser


class _Formatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Defaults in the help (those that are not None), the epilog's tables kept as written."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        if action.default is None or isinstance(action.default, bool):
            return action.help
        return super()._get_help_string(action)


def _run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from companion.adapters.camera import Frame, open_camera
    from companion.adapters.connection import ConnectionStringError, openable_connection
    from companion.clock import WallClock
    from companion.flightlog import FlightLogError
    from companion.runtime.context import FrameSourceLike
    from companion.runtime.mission import Mission
    from companion.runtime.outcome import ExitCode
    from companion.view.views import ViewError, open_live_views

    try:
        config, preset = config_from_args(args)
    except ConfigError as exc:
        print(f"companion: error: {exc}", file=sys.stderr)
        return int(ExitCode.USAGE)
    try:
        openable_connection(config.link.connect)  # a serial port must be there
    except ConnectionStringError as exc:
        print(f"companion: error: link.connect: {exc}", file=sys.stderr)
        return int(ExitCode.USAGE)
    if config.link.driver == "mavsdk" and args.signing_key is not None:
        parser.error("--signing-key (or $REDLINE_SIGNING_KEY) needs the pymavlink driver: "
                     "MAVSDK's Python API cannot sign MAVLink 2 packets")
    params, runtime, connect = config.pilot, config.runtime, config.link.connect
    if runtime.setpoint_rate_hz < 20:
        logging.getLogger("companion").warning(
            "setpoint rate %.1f Hz is below 20 Hz: PX4 may refuse or drop OFFBOARD",
            runtime.setpoint_rate_hz)
    clock = WallClock()
    try:
        recorder, tlog = _open_flight_log(args, config, preset)
    except FlightLogError as exc:
        print(f"companion: error: {exc}", file=sys.stderr)
        return int(ExitCode.USAGE)
    try:
        views = open_live_views(args.view, args.foxglove)
    except ViewError as exc:
        if recorder is not None:
            recorder.close()
        if tlog is not None:
            tlog.close()
        print(f"companion: error: {exc}", file=sys.stderr)
        return int(ExitCode.USAGE)
    for url in views.urls if views else ():
        print(f"live: {url}", flush=True)
    if listens_everywhere(connect.replace("://", ":")):
        logging.getLogger("companion").warning("%s", wildcard_warning(f"link.connect {connect}"))
    link = _make_link(config, clock, tlog, args.signing_key)

    def camera(vehicle: VehicleLink) -> tuple[FrameSourceLike, Frame]:
        return open_camera(config.link.camera, vehicle, clock=clock, params=config.camera_source,
                           discovery_timeout_s=runtime.camera_timeout_s,
                           first_frame_timeout_s=runtime.camera_timeout_s)

    mission = Mission(link, camera, params, runtime, clock, flight_log=recorder,
                      live=views.feed if views else None)

    def on_signal(signum: int, _frame: FrameType | None) -> None:
        name = signal.Signals(signum).name
        if not mission.flying:
            raise KeyboardInterrupt(name)
        logging.getLogger("companion").warning("%s received", name)
        mission.interrupt()

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        outcome = mission.run()
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        if tlog is not None:
            tlog.close()
        if views is not None:
            views.close()
    if recorder is not None:
        recorder.close(outcome.to_json())
    print(outcome.summary_line(), flush=True)
    if args.summary_json is not None:
        args.summary_json.write_text(json.dumps(outcome.to_json(), indent=2) + "\n")
    return int(outcome.code)


def _make_link(config: CompanionConfig, clock: Clock, tlog: TlogWriter | None,
               signing_key: bytes | None) -> VehicleLink:
    """The vehicle link; the pymavlink driver with the [pymavlink] section's timing."""
    from companion.adapters.links import make_link

    sink = tlog.write_packet if tlog is not None else None
    return make_link(config.link.driver, config.link.connect, clock=clock, packet_sink=sink,
                     signing_key=signing_key, pymavlink_params=config.pymavlink)


def _header(preset: str | None) -> list[str]:
    """The comment atop a printed configuration."""
    return [f"companion {__version__}: every parameter of `companion run`"
            + (f", from preset {preset}" if preset else ""),
            "Fly it with: companion run --config FILE. A key left out takes the preset's value;",
            "--connect, --max-time, ... and --set override the file (docs/design.md, 'The",
            "configuration file'). TOML has no null: \"none\" is an unset value."]


def _print_config(args: argparse.Namespace) -> int:
    """``companion config``: the effective configuration as TOML on stdout."""
    try:
        config, preset = config_from_args(args)
    except ConfigError as exc:
        print(f"companion config: error: {exc}", file=sys.stderr)
        return 2
    sys.stdout.write(to_toml(config, _header(preset), preset))
    return 0


def _open_flight_log(args: argparse.Namespace, config: CompanionConfig, preset: str | None
                     ) -> tuple[FlightRecorder | None, TlogWriter | None]:
    """The recorder (and, with the pymavlink driver, the .tlog) of ``companion run``."""
    from companion.flightlog import (
        LOG_FILE,
        TLOG_FILE,
        FlightRecorder,
        TlogWriter,
        WriterParams,
        flight_info,
        prepare_log_dir,
    )
    from companion.flightlog.schema import META_SETUP, dumps

    if args.no_log:
        return None, None
    folder = prepare_log_dir(args.log)
    link = config.link
    pymavlink = link.driver == "pymavlink"
    tlog_text = TLOG_FILE if pymavlink else (
        "none: MAVLink traffic is not captured with --driver mavsdk (MAVSDK owns the "
        "connection); use --driver pymavlink for a .tlog")
    recorder = FlightRecorder(folder / LOG_FILE, background=True,
                              params=WriterParams(fsync=True))
    recorder.metadata("redline.flight", flight_info(
        "companion run", "wall", tlog_text, argv=dumps(sys.argv[1:]), driver=link.driver,
        connect=link.connect, camera=str(link.camera), preset=str(preset)))
    recorder.metadata(META_SETUP, {
        "runtime_params": dumps(dataclasses.asdict(config.runtime)),
        "config": to_toml(config, _header(preset), preset)})
    tlog = TlogWriter(folder / TLOG_FILE) if pymavlink else None
    logging.getLogger("companion").info("flight log: %s", folder)
    return recorder, tlog


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``companion`` command; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if getattr(args, "verbose", False) else logging.INFO,
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
                        stream=sys.stderr)
    if args.command == "run":
        return _run(args, parser)
    if args.command == "config":
        return _print_config(args)
    if args.command == "replay":
        from companion.replay import run_replay

        return run_replay(args)
    parser.error(f"unknown command {args.command!r}")
    return 2  # pragma: no cover - parser.error exits


if __name__ == "__main__":
    raise SystemExit(main())
