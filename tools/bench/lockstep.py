"""Lockstep real-time factor of a whole mission (physics, rendering, IPS, planner).

Flies the default track (or --track) --runs times with the companion as the pilot and prints
simulated seconds per wall second, median over the runs, plus where the time goes: the same
mission flown with a pilot that never looks at its frames gives the physics+rendering share.

    redline-bench-lockstep [--runs 3] [--track NAME_OR_CSV] [--json]
"""

from __future__ import annotations

import argparse
import json
import statistics

import cv2

from companion.core.params import DEFAULT_PRESET
from simbridge.harness.flights import fly_preset
from simbridge.lockstep.metrics import compute_metrics
from simbridge.lockstep.runner import LockstepParams
from simbridge.world.track import resolve_track


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="redline-bench-lockstep",
                                 description=(__doc__ or "").split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=3, help="missions to fly (default: %(default)s)")
    ap.add_argument("--track", default="mathworks_default", help="track (default: %(default)s)")
    ap.add_argument("--preset", default=DEFAULT_PRESET,
                    help="companion preset (default: %(default)s)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args(argv)
    cv2.setNumThreads(1)
    track = resolve_track(args.track)
    sim = LockstepParams()
    factors, walls, sims = [], [], []
    for _ in range(args.runs):
        m = compute_metrics(fly_preset(track, sim, args.preset))
        factors.append(m.real_time_factor)
        walls.append(m.wall_time_s)
        sims.append(m.sim_time_s)
    result = {
        "track": track.name,
        "runs": args.runs,
        "sim_time_s": sims[0],
        "wall_time_s_median": statistics.median(walls),
        "real_time_factor_median": statistics.median(factors),
        "real_time_factor_min": min(factors),
    }
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(f"{track.name}: {sims[0]:.1f} s simulated; wall {result['wall_time_s_median']:.3f} s "
              f"median of {args.runs}; real-time factor {result['real_time_factor_median']:.0f}x "
              f"(min {result['real_time_factor_min']:.0f}x)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
