"""Make the flight recordings in tests/data: short lockstep flights recorded as flight logs.

    redline-make-test-recordings [--out tests/data] [--only NAME ...] [--preset P]

Each recording is a whole flight (the core is stateful, so replay starts at the take-off) on
a short track: a straight run ending with the marker approach and landing, a sharp corner,
the same corner seen through a degraded camera (noise, blur, dim light),
and a line that ends with no marker (hold, then a safe landing). The tests replay them and
check the IPS results and decisions. Run this again after an intended change of the core's
behaviour (the replay tests then say which decision changed); the files are overwritten.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import sys
from dataclasses import dataclass, field
from pathlib import Path

from companion.core.params import DEFAULT_PRESET, PRESETS
from simbridge.harness.flights import fly_preset
from simbridge.lockstep.metrics import compute_metrics
from simbridge.lockstep.runner import LockstepParams
from simbridge.sensors.camera import CameraParams
from simbridge.world.floor import FloorParams
from simbridge.world.track import parse_track_csv

PROG = "redline-make-test-recordings"
REPO = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Recording:
    """One test flight: its track and how the camera sees it."""

    name: str
    description: str
    track_csv: str
    camera: dict[str, float] = field(default_factory=dict)  # CameraParams overrides
    floor: dict[str, object] = field(default_factory=dict)  # FloorParams overrides
    max_time_s: float = 40.0
    seed: int = 1


# Lines start 2 cm ahead of the vehicle: none of it lies behind the take-off point.
RECORDINGS = (
    Recording("straight", "a 1 m straight line, then the marker approach and landing", """\
strip_start,0.02,0.00,0.10
strip_end,1.00,0.00,0.10
marker,1.15,0.00,0.20
"""),
    Recording("corner", "0.6 m north, a sharp 135 degree turn back south-east, the marker", """\
strip_start,0.02,0.00,0.10
strip_end,0.60,0.00,0.10
strip_start,0.60,0.00,0.10
strip_end,0.25,0.35,0.10
marker,0.15,0.45,0.20
"""),
    Recording("degraded", "the corner through a noisy, blurred, dim camera (PNG keeps the "
              "noise losslessly, so this one is the largest file)", """\
strip_start,0.02,0.00,0.10
strip_end,0.60,0.00,0.10
strip_start,0.60,0.00,0.10
strip_end,0.25,0.35,0.10
marker,0.15,0.45,0.20
""", camera={"noise_std": 2.5, "blur_px": 1.0, "exposure": 0.7}),
    Recording("no_marker", "a line that ends with no marker: hold, then land off the marker",
              """\
strip_start,0.02,0.00,0.10
strip_end,0.60,0.00,0.10
marker,2.50,2.50,0.20
"""),
)


def make(rec: Recording, out_dir: Path, preset_name: str) -> str:
    """Fly ``rec`` and write ``out_dir/NAME.mcap``; returns a one-line summary."""
    track = parse_track_csv(rec.track_csv, rec.name, source=f"recording {rec.name}")
    sim = LockstepParams(camera=dataclasses.replace(CameraParams(), **rec.camera),  # type: ignore[arg-type]
                         floor=dataclasses.replace(FloorParams(), **rec.floor),  # type: ignore[arg-type]
                         max_time_s=rec.max_time_s, seed=rec.seed)
    path = out_dir / f"{rec.name}.mcap"
    path.unlink(missing_ok=True)
    flight = fly_preset(track, sim, preset_name, log_file=path,
                        argv=[f"{PROG} --only {rec.name}"])
    m = compute_metrics(flight)
    verdict = "landed on the marker" if m.success else f"({m.failure})"
    return (f"{rec.name:<10} {flight.sim_time_s:5.1f} s, {flight.frames:3d} frames, "
            f"{path.stat().st_size / 1e3:7.1f} kB  {verdict}")


def main(argv: list[str] | None = None) -> int:
    logging.basicConfig(level=logging.WARNING)
    ap = argparse.ArgumentParser(prog=PROG, description=(__doc__ or "").split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=REPO / "tests" / "data",
                    help="folder for the .mcap files (default: tests/data)")
    ap.add_argument("--only", nargs="+", choices=[r.name for r in RECORDINGS],
                    help="make only these recordings")
    ap.add_argument("--preset", default=DEFAULT_PRESET, choices=sorted(PRESETS),
                    help="companion preset to fly (default: %(default)s)")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    total = 0
    for rec in RECORDINGS:
        if args.only and rec.name not in args.only:
            continue
        print(make(rec, args.out, args.preset), flush=True)
        total += (args.out / f"{rec.name}.mcap").stat().st_size
    print(f"{total / 1e6:.2f} MB in {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
