"""Print a flight's metrics from its flight log (the simulator's definition of them).

    redline-flight-metrics LOG [--track NAME_OR_CSV [--offset N,E] [--yaw DEG]] [--json]

LOG is a log folder or its flight.mcap. The path and landing errors need the track: lockstep
logs carry it; for a real flight pass --track (a built-in name or a CSV). Positions are the
autopilot's estimate as the companion received it (the telemetry), not ground truth.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

from companion.flightlog import FlightLogError, read_flight_log
from simbridge.harness.log_metrics import flight_metrics, flight_track
from simbridge.world.track import TrackError

from .report import Failure, report
from .track_options import add_placed_track_arguments

PROG = "redline-flight-metrics"


def format_metrics(m: dict[str, Any]) -> str:
    lines = [f"flight log {m['log']} ({m['source']})"]
    if m["truncated"]:
        lines.append(f"  cut short: {m['truncated']}")
    skip = {"log", "source", "truncated", "time_in_state_s", "outcome"}
    for key, value in m.items():
        if key in skip:
            continue
        text = f"{value:.4f}" if isinstance(value, float) else str(value)
        lines.append(f"  {key:<32}{text}")
    for state, t in m["time_in_state_s"].items():
        lines.append(f"  {'t in ' + state + ' [s]':<32}{t:.2f}")
    if m["outcome"] and "message" in m["outcome"]:
        lines.append(f"  {'outcome':<32}{m['outcome'].get('code_name')}: "
                     f"{m['outcome']['message']}")
    return "\n".join(lines)


def _metrics_text(args: argparse.Namespace) -> str:
    flight = read_flight_log(args.log)
    metrics = flight_metrics(flight, flight_track(flight, args.track, args.offset, args.yaw))
    return json.dumps(metrics, indent=2) if args.json else format_metrics(metrics)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog=PROG, description=(__doc__ or "").split("\n\n")[0],
                                 epilog="exit codes: 0 printed, 2 bad log or track")
    ap.add_argument("log", help="flight log folder or .mcap file")
    add_placed_track_arguments(ap)
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args(argv)
    return report(PROG, lambda: _metrics_text(args), Failure((FlightLogError, TrackError), 2))


if __name__ == "__main__":
    raise SystemExit(main())
