"""The flight-log tools' --track, --offset and --yaw: the track a log flew, and where it lay."""

from __future__ import annotations

import argparse

from simbridge.cli.options import north_east_arg


def add_placed_track_arguments(ap: argparse.ArgumentParser) -> None:
    """--track, and where ``simbridge camera`` put it in the vehicle's frame (--offset, --yaw)."""
    ap.add_argument("--track", help="track for path/landing errors (built-in name or CSV); "
                                    "default: the one in the log, if any")
    ap.add_argument("--offset", metavar="N,E", type=north_east_arg, default=(0.0, 0.0),
                    help="local north,east (m) of the track's origin: the vehicle's position "
                    "when `simbridge camera` started, as its log says (default: 0,0)")
    ap.add_argument("--yaw", metavar="DEG", type=float, default=0.0,
                    help="the track's north axis, degrees clockwise from local north "
                    "(`simbridge camera --yaw`)")
