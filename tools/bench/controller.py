#!/usr/bin/env python3
"""Microseconds per position-controller update, for each controller preset.

The states come from one closed-loop flight per preset (take off, then fly the corners of a
square); every repetition replays them through a fresh controller, and the median over the
repetitions is printed. Times are this thread's CPU time, so other processes' load counts only
through the caches they share. With ``--baseline REV`` the controllers of that git revision are
loaded into the same process and timed interleaved with the current ones, on the same states:
the median of the per-repetition ratios current / baseline is printed (below 1: faster), and
whether the thrusts are the same to the bit.

    redline-bench-controller [--reps 31] [--steps 4000] [--baseline REV] [--json]
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import io
import json
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from importlib.machinery import PathFinder
from pathlib import Path
from types import ModuleType
from typing import Any

from simbridge.autopilot.estimate import EstimatedState
from simbridge.vehicle import controller as current
from simbridge.vehicle.controller_params import CONTROLLER_PRESETS
from simbridge.vehicle.quadrotor import MamboParams, Quadrotor

DT_S = 1.0 / 200.0  # the autopilot's default physics step
_CORNERS = ((0.0, 0.0, -1.1), (1.0, 0.0, -1.1), (1.0, 1.0, -1.0), (0.0, 1.0, -1.2))


Sample = tuple[EstimatedState, tuple[float, float, float], float]


def _copy(v: Quadrotor) -> EstimatedState:
    """The vehicle state a controller reads, copied."""
    state = EstimatedState()
    for name in EstimatedState.__slots__:
        setattr(state, name, getattr(v, name))
    return state


@dataclass(frozen=True)
class Timing:
    """One preset's result."""

    preset: str
    us_per_update: float
    baseline_us_per_update: float | None = None
    ratio: float | None = None  # median over the repetitions of current / baseline
    same_thrusts: bool | None = None


def flight(preset: str, steps: int) -> list[Sample]:
    """The states, targets and yaws of a closed-loop flight with the current controller."""
    vehicle = Quadrotor(MamboParams())
    ctl = _create(current, preset)
    out: list[Sample] = []
    for k in range(steps):
        target = _CORNERS[(k * len(_CORNERS)) // steps]
        yaw = 0.3 if k > steps // 2 else 0.0
        state = _copy(vehicle)
        out.append((state, target, yaw))
        vehicle.step(DT_S, ctl.update(DT_S, state, target, yaw))
    return out


def load_baseline(rev: str) -> ModuleType:
    """``simbridge.vehicle.controller`` as it was at git revision ``rev``: that revision's
    ``simbridge`` package is imported from a copy, as a second package beside the current one."""
    root = Path(__file__).resolve().parents[2]
    archive = subprocess.run(["git", "-C", str(root), "archive", rev, "simbridge"],
                             check=True, capture_output=True).stdout
    ours = {k: m for k, m in sys.modules.items() if k == "simbridge" or k.startswith("simbridge.")}
    with tempfile.TemporaryDirectory(prefix="bench-controller-") as copy:
        with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
            tar.extractall(copy, filter="data")
        for k in ours:
            del sys.modules[k]
        try:
            spec = PathFinder.find_spec("simbridge", [copy])
            assert spec is not None and spec.loader is not None
            package = importlib.util.module_from_spec(spec)
            sys.modules["simbridge"] = package
            spec.loader.exec_module(package)
            return importlib.import_module("simbridge.vehicle.controller")  # from the copy
        finally:
            for k in [k for k in sys.modules if k == "simbridge" or k.startswith("simbridge.")]:
                del sys.modules[k]
            sys.modules.update(ours)


def _create(module: Any, preset: str) -> Any:
    """A fresh controller from ``module`` (revisions before ``create_controller`` had
    ``PositionController.create``)."""
    create = getattr(module, "create_controller", None) or module.PositionController.create
    return create(preset, MamboParams())


def replay(module: Any, preset: str, samples: Sequence[Sample]) -> tuple[float, list[Any]]:
    """CPU seconds (this thread's) to run every sample through a fresh controller, and its
    thrusts."""
    ctl = _create(module, preset)
    update: Callable[..., Any] = ctl.update
    dt = DT_S
    t0 = time.thread_time()
    thrusts = [update(dt, s, target, yaw) for s, target, yaw in samples]
    return time.thread_time() - t0, thrusts


def measure(preset: str, steps: int, reps: int, baseline: Any | None) -> Timing:
    """The median over ``reps``; with a baseline, the two alternate which runs first."""
    samples = flight(preset, steps)
    ours: list[float] = []
    theirs: list[float] = []
    same = True
    for rep in range(reps):
        if baseline is not None and rep % 2:
            seconds, base_thrusts = replay(baseline, preset, samples)
            theirs.append(seconds)
        seconds, thrusts = replay(current, preset, samples)
        ours.append(seconds)
        if baseline is not None and not rep % 2:
            seconds, base_thrusts = replay(baseline, preset, samples)
            theirs.append(seconds)
        if baseline is not None:
            same = same and thrusts == base_thrusts
    us = statistics.median(ours) / steps * 1e6
    if baseline is None:
        return Timing(preset, us)
    ratio = statistics.median(a / b for a, b in zip(ours, theirs, strict=True))
    return Timing(preset, us, statistics.median(theirs) / steps * 1e6, ratio, same)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0])
    ap.add_argument("--reps", type=int, default=31, help="repetitions (default: %(default)s)")
    ap.add_argument("--steps", type=int, default=4000,
                    help="updates per repetition (default: %(default)s)")
    ap.add_argument("--baseline", metavar="REV",
                    help="git revision whose controller to time alongside, in this process")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args(argv)
    if args.reps < 1 or args.steps < len(_CORNERS):
        ap.error("--reps must be >= 1 and --steps >= 4")
    baseline = load_baseline(args.baseline) if args.baseline else None
    results = [measure(p, args.steps, args.reps, baseline) for p in CONTROLLER_PRESETS]
    if args.json:
        print(json.dumps({"reps": args.reps, "steps": args.steps, "baseline": args.baseline,
                          "presets": [vars(r) for r in results]},
                         indent=2))
        return 0
    for r in results:
        line = f"{r.preset:9s} {r.us_per_update:6.2f} us/update (median of {args.reps})"
        if r.ratio is not None:
            line += (f"; {args.baseline}: {r.baseline_us_per_update:6.2f} us, ratio "
                     f"{r.ratio:.3f}, thrusts {'identical' if r.same_thrusts else 'DIFFER'}")
        print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
