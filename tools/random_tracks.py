"""Fly random tracks in lockstep with several presets and print each one's success rate.

    redline-random-tracks [--seeds 0-19] [--presets paper,authors,redline] [--json]

Every failure is listed with its reason, so a regression shows where it happened.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import sys

from companion.core.params import PRESETS
from simbridge.harness.flights import fly_preset
from simbridge.lockstep.metrics import compute_metrics
from simbridge.lockstep.runner import LockstepParams
from simbridge.world.track import random_track


@dataclasses.dataclass(frozen=True)
class Summary:
    tracks: int
    succeeded: int
    mean_mission_time_s: float | None  # over the successful flights
    failures: dict[int, str | None]


def _seeds(text: str) -> range:
    lo, _, hi = text.partition("-")
    return range(int(lo), int(hi or lo) + 1)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="redline-random-tracks",
                                 description=(__doc__ or "").split("\n\n")[0])
    ap.add_argument("--seeds", default="0-19",
                    help="seed range A-B, inclusive (default: %(default)s)")
    ap.add_argument("--presets", default=",".join(PRESETS),
                    help="comma-separated presets (default: %(default)s)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args(argv)
    logging.disable(logging.INFO)
    seeds = _seeds(args.seeds)
    sim = LockstepParams()
    report: dict[str, Summary] = {}
    for name in args.presets.split(","):
        failures: dict[int, str | None] = {}
        times: list[float] = []
        for seed in seeds:
            m = compute_metrics(fly_preset(random_track(seed), sim, name))
            if m.success and m.mission_time_s is not None:
                times.append(m.mission_time_s)
            else:
                failures[seed] = m.failure
            print(f"{name} seed {seed}: {'ok' if m.success else m.failure}", file=sys.stderr)
        report[name] = Summary(len(seeds), len(seeds) - len(failures),
                               sum(times) / len(times) if times else None, failures)
    if args.json:
        print(json.dumps({k: dataclasses.asdict(v) for k, v in report.items()}, indent=2))
    else:
        for name, r in report.items():
            mean = f"{r.mean_mission_time_s:.1f} s" if r.mean_mission_time_s else "-"
            print(f"{name:8s} {r.succeeded}/{r.tracks} random tracks (seeds {args.seeds}); "
                  f"mean mission time of the successes {mean}")
            for seed, why in r.failures.items():
                print(f"    seed {seed}: {why}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
