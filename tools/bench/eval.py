"""The scoreboard's throughput: missions per second, one worker against a pool.

Flies the same missions of ``simbridge eval`` twice, in this process and on ``--workers``
spawned workers (start-up paid once per worker), and prints missions per second of each, the
pool's speed-up over one worker, and whether both gave identical rows.

    redline-bench-eval [--corpus standard] [--presets redline,paper,authors] [--workers 2]
"""

from __future__ import annotations

import argparse
import json
import logging
import time

from simbridge.eval.corpus import CORPORA, CorpusSpec, corpus_tracks
from simbridge.eval.missions import Mission, missions
from simbridge.eval.pool import default_workers, fly_all


def _timed(todo: list[Mission], workers: int) -> tuple[float, list[dict[str, object]]]:
    wall0 = time.perf_counter()
    rows = fly_all(todo, workers)
    return time.perf_counter() - wall0, rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="redline-bench-eval",
                                 description=(__doc__ or "").split("\n\n")[0])
    ap.add_argument("--corpus", default="standard", choices=sorted(CORPORA),
                    help="tracks (default: %(default)s)")
    ap.add_argument("--presets", default="redline,paper,authors",
                    help="comma-separated presets (default: %(default)s)")
    ap.add_argument("--workers", type=int, default=default_workers(),
                    help="workers of the pool (default: this machine's cores, %(default)s)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args(argv)
    if args.workers < 1:
        ap.error("--workers must be >= 1")
    logging.getLogger().setLevel(logging.WARNING)
    tracks = corpus_tracks(CorpusSpec(args.corpus))
    todo = missions(args.presets.split(","), tracks, ("clean",), 1)
    serial_s, serial_rows = _timed(todo, 1)
    pool_s, pool_rows = _timed(todo, args.workers)
    result = {
        "missions": len(todo),
        "workers": args.workers,
        "serial_missions_per_s": len(todo) / serial_s,
        "pool_missions_per_s": len(todo) / pool_s,
        "speed_up": serial_s / pool_s,
        "identical_rows": serial_rows == pool_rows,
    }
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(f"{result['missions']} missions ({args.corpus} corpus, clean): "
              f"{result['serial_missions_per_s']:.2f} missions/s on 1 worker, "
              f"{result['pool_missions_per_s']:.2f} on {args.workers} "
              f"({result['speed_up']:.2f}x); rows identical: {result['identical_rows']}")
    return 0
