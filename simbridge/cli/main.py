"""The ``simbridge`` command: ``serve`` (the default) runs a MAVLink vehicle in real time,
``fly`` flies one lockstep mission with the companion as the pilot, ``camera --follow`` renders
the downward camera for another MAVLink vehicle (a real flight stack's SITL)."""

from __future__ import annotations

import argparse
import logging
import sys

from simbridge import __version__


def build_parser() -> argparse.ArgumentParser:
    from simbridge.cli import camera as follow_cli
    from simbridge.cli.serve import add_serve_arguments
    from simbridge.harness.fly import add_fly_arguments

    parser = argparse.ArgumentParser(
        prog="simbridge",
        description="Simulated Mambo-class quadrotor with a downward camera over a red-line "
        "track. With no command it serves a MAVLink vehicle (like `simbridge serve`).",
    )
    parser.add_argument("--version", action="version", version=f"simbridge {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="log debug messages")
    # -v after the command too (`simbridge serve -v`); SUPPRESS keeps a top-level -v.
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("-v", "--verbose", action="store_true", default=argparse.SUPPRESS,
                        help="log debug messages")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    serve = sub.add_parser("serve", help="run the vehicle in real time, speaking MAVLink as PX4 "
                           "or ArduPilot, with its camera as an MJPEG stream (default)",
                           parents=[common],
                           formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    add_serve_arguments(serve)
    fly = sub.add_parser("fly", help="fly one mission headless on simulated time and print "
                         "the competition's metrics", parents=[common])
    add_fly_arguments(fly)
    camera = sub.add_parser("camera", help="render the downward camera over the track for an "
                            "external vehicle (ArduPilot or PX4 SITL) and announce it on its link",
                            description=(follow_cli.__doc__ or "").split("\n\n")[1],
                            parents=[common],
                            formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    follow_cli.add_camera_arguments(camera)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    if not set(argv) & {"serve", "fly", "camera", "-h", "--help", "--version"}:
        argv = ["serve", *argv]  # `simbridge [options]` is `simbridge serve [options]`
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO,
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    if args.command == "fly":
        from simbridge.harness.fly import run_fly

        return run_fly(args)
    if args.command == "camera":
        from simbridge.cli.camera import run_camera

        return run_camera(args)
    from simbridge.cli.serve import run_serve

    return run_serve(args)
