"""redline-fuzz: hostile input into every receive path of Redline, seeded and counted.

Targets (README, "Fuzzing"):
  companion-link   COUNT random datagrams, then COUNT well-formed MAVLink 2 packets (random ids
                   of the dialect, payloads with NaN, inf, +-1e30, extremes; half from the
                   vehicle's own ids) into a companion PymavlinkLink on UDP 127.0.0.1, flying a
                   real `python -m simbridge serve` and streaming setpoints from its telemetry
  companion-run    the same (packets from other systems than the vehicle) into real
                   `companion run` processes flying `simbridge serve` (its camera too), one
                   flight after another until all are sent; each must end with its own exit code
  simbridge-serve  the same into the `simbridge serve` process, flown by a companion link
  frames           COUNT random and truncated frames into the IPS, random and truncated JPEG
                   and video files and an HTTP MJPEG stream of garbage into the camera source
  files            COUNT truncated and byte-flipped flight logs (tests/data/*.mcap) into
                   `companion replay`, and random and damaged track CSVs into the track loader

Each prints what it sent, what was dropped or refused (and why), the clear errors, and the
crashes (tracebacks, dead threads), hangs (timeouts) and non-finite values acted on, which must
all be 0: then the exit code is 0, else 1.

    redline-fuzz companion-link --count 100000 --seed 1
"""

from __future__ import annotations

import argparse
import logging
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

from . import file_targets, frame_targets, mavlink_targets, run_target
from .counts import Counts

TARGETS: dict[str, Callable[[int, int, Path], Counts]] = {
    "companion-link": mavlink_targets.companion_link,
    "companion-run": run_target.companion_run,
    "simbridge-serve": mavlink_targets.simbridge_serve,
    "frames": frame_targets.frames,
    "files": file_targets.files,
}
_DEFAULT_COUNTS = {"companion-link": 100_000, "companion-run": 100_000,
                   "simbridge-serve": 100_000, "frames": 4000, "files": 1000}


def _count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="redline-fuzz", description=(__doc__ or "").split("\n\n")[0],
                                 epilog=(__doc__ or "").split("\n\n", 1)[1],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("targets", nargs="+", choices=sorted(TARGETS), metavar="TARGET",
                    help=f"what to fuzz: {', '.join(TARGETS)}")
    ap.add_argument("--count", type=_count, default=None,
                    help="inputs of each kind (default: companion-link, companion-run and "
                         "simbridge-serve 100000 datagrams + 100000 packets, frames 4000, "
                         "files 1000)")
    ap.add_argument("--seed", type=int, default=0, help="seed of every random choice "
                    "(default: %(default)s)")
    ap.add_argument("-v", "--verbose", action="store_true",
                    help="show the warnings of the parts fuzzed (each input dropped says why)")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING if args.verbose else logging.ERROR,
                        format="%(levelname)s %(name)s: %(message)s", stream=sys.stderr)
    failed = False
    for target in args.targets:
        count = args.count or _DEFAULT_COUNTS[target]
        with tempfile.TemporaryDirectory(prefix=f"redline-fuzz-{target}-") as tmp:
            try:
                counts = TARGETS[target](args.seed, count, Path(tmp))
            except mavlink_targets.FuzzSetupError as exc:
                print(f"redline-fuzz: error: {target}: {exc}", file=sys.stderr)
                return 1
        print(counts.report(), flush=True)
        failed = failed or counts.failed
    return 1 if failed else 0
