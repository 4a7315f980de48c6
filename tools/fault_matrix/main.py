"""The ``redline-fault-matrix`` command line: choose scenarios, fly them, print the table."""

from __future__ import annotations

import argparse
import json
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from redline_tools.fault_matrix.flight import FlightError, FlightSetup, fly
from redline_tools.fault_matrix.judge import Row, judge
from redline_tools.fault_matrix.scenarios import Scenario, select
from simbridge.world.track import TrackError, resolve_track

EPILOG = """\
examples:
  redline-fault-matrix                         every scenario, both autopilots where listed
  redline-fault-matrix --only 'camera/*'       the camera faults
  redline-fault-matrix --fast --jobs 2         the scenarios that end in seconds
  redline-fault-matrix --list                  the scenarios and their serve options

exit codes: 0 every row safe (landed or holding, inside the fence, log replays bit for bit),
1 some row is not, 2 bad command line or a flight that could not be started
"""


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="redline-fault-matrix", epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Fly the default track through every fault simbridge can inject (real "
        "simbridge serve and companion run processes on 127.0.0.1) and print one row per "
        "scenario: how it ended, the exit code, the largest distance from the line, whether "
        "the fence was crossed and whether the flight log replays bit for bit.")
    p.add_argument("--only", metavar="PATTERN", action="append",
                   help="scenarios whose name matches (shell pattern, e.g. 'link/*'); repeatable")
    p.add_argument("--fast", action="store_true", help="only the scenarios that end in seconds")
    p.add_argument("--persona", choices=("px4", "ardupilot", "both"), default="both",
                   help="fly each scenario with this autopilot (both: as each scenario lists)")
    p.add_argument("--track", default="mathworks_default",
                   help="built-in track name or track CSV (default: %(default)s)")
    p.add_argument("--seed", type=int, default=1, help="seed of every fault (default: 1)")
    p.add_argument("--jobs", type=int, default=1,
                   help="flights at once (each is two real-time processes; default: 1)")
    p.add_argument("--out", type=Path, default=None,
                   help="folder for every flight's logs (default: fault-matrix-YYYYmmdd-HHMMSS)")
    p.add_argument("--markdown", type=Path, help="also write the table as Markdown to PATH")
    p.add_argument("--json", type=Path, help="also write the rows as JSON to PATH")
    p.add_argument("--list", action="store_true", help="list the scenarios and exit")
    return p


def flights(scenarios: list[Scenario], persona: str) -> list[tuple[Scenario, str]]:
    """(scenario, persona) pairs to fly."""
    return [(s, p) for s in scenarios for p in s.personas if persona in ("both", p)]


def format_table(rows: list[Row], markdown: bool = False) -> str:
    """The matrix as aligned text, or as a Markdown table."""
    head = ("scenario", "autopilot", "ending", "exit", "max from line", "fence", "log replays")
    body = [(r.scenario, r.persona, r.ending, "killed" if r.exit_code is None else
             str(r.exit_code),
             "-" if r.max_line_distance_m is None else f"{r.max_line_distance_m:.2f} m",
             "CROSSED" if r.fence_crossed else "inside",
             {True: "bit for bit", False: "DIVERGED", None: "no log"}[r.log_replays])
            for r in rows]
    if markdown:
        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        return "\n".join(lines + ["| " + " | ".join(b) + " |" for b in body])
    widths = [max(len(x) for x in col) for col in zip(head, *body, strict=True)]
    return "\n".join("  ".join(x.ljust(w) for x, w in zip(line, widths, strict=True)).rstrip()
                     for line in [head, *body])


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.jobs < 1:
        print("redline-fault-matrix: error: --jobs must be >= 1", file=sys.stderr)
        return 2
    todo = flights(select(args.only, args.fast), args.persona)
    if args.list:
        for s, persona in todo:
            print(f"{s.name:32s} {persona:10s} {' '.join(s.serve_args)}")
        return 0
    if not todo:
        print("redline-fault-matrix: error: no scenario matches", file=sys.stderr)
        return 2
    try:
        track = resolve_track(args.track)
    except TrackError as exc:
        print(f"redline-fault-matrix: error: {exc}", file=sys.stderr)
        return 2
    out = args.out or Path(time.strftime("fault-matrix-%Y%m%d-%H%M%S"))
    setup = FlightSetup(out, args.track, args.seed)
    started = time.monotonic()

    def one(index: int, scenario: Scenario, persona: str) -> Row:
        flight = fly(setup, scenario.name, persona, scenario.serve_args)
        row = judge(scenario.name, persona, track, flight.truth, flight.summary,
                    flight.exit_code, flight.log_replays)
        print(f"[{index + 1}/{len(todo)}] {scenario.name} {persona}: {row.ending} "
              f"(exit {row.exit_code}) at {time.monotonic() - started:.0f} s",
              file=sys.stderr, flush=True)
        return row

    try:
        with ThreadPoolExecutor(max_workers=args.jobs) as pool:
            rows = list(pool.map(lambda job: one(*job),
                                 [(i, s, p) for i, (s, p) in enumerate(todo)]))
    except FlightError as exc:
        print(f"redline-fault-matrix: error: {exc}", file=sys.stderr)
        return 2
    print(format_table(rows))
    if args.markdown:
        args.markdown.write_text(format_table(rows, markdown=True) + "\n")
    if args.json:
        args.json.write_text(json.dumps([r.as_dict() for r in rows], indent=2) + "\n")
    unsafe = [r for r in rows if not r.safe]
    print(f"{len(rows) - len(unsafe)} of {len(rows)} safe (landed or holding, inside the fence, "
          f"log replays bit for bit); flights in {out}")
    return 1 if unsafe else 0
