"""The ``simbridge`` command: ``serve`` (the default) runs a MAVLink vehicle in real time,
``fly`` flies one lockstep mission with the companion as the pilot, ``eval`` the scoreboard
(many missions, one table per condition), ``camera --follow`` renders
the downward camera for another MAVLink vehicle (a real flight stack's SITL), ``proxy`` puts a
lossy, late link between two MAVLink endpoints."""

from __future__ import annotations

import argparse
import logging
import sys

from simbridge import __version__
from simbridge.cli import camera, fly, proxy, serve
from simbridge.cli import eval as eval_command

COMMANDS = ("serve", "fly", "eval", "camera", "proxy")
_TOP_LEVEL_FLAGS = ("-v", "--verbose")  # options before the command that take no value
_NOT_SERVE = (*COMMANDS, "-h", "--help", "--version")


def build_parser() -> argparse.ArgumentParser:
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
    p = sub.add_parser("serve", help="run the vehicle in real time, speaking MAVLink as PX4 "
                       "or ArduPilot, with its camera as an MJPEG stream (default)",
                       parents=[common], formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    serve.add_serve_arguments(p)
    p = sub.add_parser("fly", help="fly one mission headless on simulated time and print "
                       "the competition's metrics", parents=[common])
    fly.add_fly_arguments(p)
    p = sub.add_parser("eval", help="the scoreboard: fly every preset over a corpus of tracks "
                       "and camera conditions in lockstep, one table per condition",
                       description="The scoreboard: fly every preset over a corpus of tracks, "
                       "under each camera/floor condition, for a number of seeds, in lockstep, "
                       "and print one table per condition (rows: presets).", parents=[common])
    eval_command.add_eval_arguments(p)
    p = sub.add_parser("camera", help="render the downward camera over the track for an "
                       "external vehicle (ArduPilot or PX4 SITL) and announce it on its link",
                       description=(camera.__doc__ or "").split("\n\n")[1],
                       parents=[common], formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    camera.add_camera_arguments(p)
    p = sub.add_parser("proxy", help="relay MAVLink between two endpoints through a lossy, "
                       "late, duplicating, corrupting link (fault injection)",
                       description=(proxy.__doc__ or "").split("\n\n")[1],
                       parents=[common], formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    proxy.add_proxy_arguments(p)
    return parser


def with_command(argv: list[str]) -> list[str]:
    """``argv`` with ``serve`` put first unless, past the top-level flags, it starts with a
    command or asks for help or the version: ``simbridge [options]`` is ``simbridge serve
    [options]``, also when an option's value is a command's name (``--track fly``)."""
    first = next((a for a in argv if a not in _TOP_LEVEL_FLAGS), None)
    return argv if first in _NOT_SERVE else ["serve", *argv]


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``simbridge`` command; returns the exit code."""
    args = build_parser().parse_args(with_command(list(sys.argv[1:] if argv is None else argv)))
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO,
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    if args.command == "fly":
        return fly.run_fly(args)
    if args.command == "eval":
        return eval_command.run_eval(args)
    if args.command == "camera":
        return camera.run_camera(args)
    if args.command == "proxy":
        return proxy.run_proxy(args)
    return serve.run_serve(args)
