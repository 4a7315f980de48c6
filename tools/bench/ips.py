"""Time the complete IPS (paper Algorithm 2, marker detection on) against Canny + HoughLinesP.

Frames are drawn with cv2 on a grey floor: a red line through the image centre at 12
bearings (line following) and, for each bearing, the line ending in the red end marker ahead.
Sizes 160x120 (the competition camera) and 640x480; widths scale with the frame (10 cm line
= 17 px, 20 cm marker = 33 px at 160x120). One core: cv2.setNumThreads(1).

    redline-bench-ips [--frames N] [--preset paper|authors] [--json]
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import sys
import time
from collections.abc import Callable
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from companion.core.ips import ImageProcessor
from companion.core.kernel_set import compiled, opencv
from companion.core.params import PRESETS, preset

SIZES = ((160, 120), (640, 480))
BEARINGS_DEG = tuple(range(0, 360, 30))
LINE_PX = 17.0  # 10 cm line at 160x120 (the contract's 15..19 px)
MARKER_PX = 33.0  # 20 cm disc at 160x120 (29..38 px)
MARKER_AHEAD_PX = 35.0  # marker centre this far ahead of the image centre
TARGET_US = {160: 100.0, 640: 1000.0}  # the project's per-frame targets
FLOOR_RGB = (128, 128, 128)
RED_RGB = (255, 0, 0)

Frame = NDArray[np.uint8]


def make_frames(width: int, height: int) -> list[tuple[str, Frame]]:
    """(kind, frame) for every bearing: 'line' (through the centre) and 'marker' (line end)."""
    s = width / 160
    cx, cy = width / 2, height / 2
    frames: list[tuple[str, Frame]] = []
    for bearing in BEARINGS_DEG:
        b = math.radians(bearing)
        ux, uy = math.sin(b), -math.cos(b)  # image direction of the bearing (x right, y down)
        far = 2 * (width + height)
        back = (round(cx - far * ux), round(cy - far * uy))
        ahead = (round(cx + far * ux), round(cy + far * uy))
        marker = (round(cx + MARKER_AHEAD_PX * s * ux), round(cy + MARKER_AHEAD_PX * s * uy))
        line = np.full((height, width, 3), FLOOR_RGB, np.uint8)
        cv2.line(line, back, ahead, RED_RGB, round(LINE_PX * s))
        end = np.full((height, width, 3), FLOOR_RGB, np.uint8)
        cv2.line(end, back, marker, RED_RGB, round(LINE_PX * s))
        cv2.circle(end, marker, round(MARKER_PX * s / 2), RED_RGB, -1)
        frames += [("line", line), ("marker", end)]
    return frames


def time_per_frame(
    frames: list[tuple[str, Frame]], n: int, run: Callable[[Frame], object]
) -> dict[str, list[float]]:
    """Microseconds per call of ``run``, cycling through ``frames`` n times (after a warm-up)."""
    for _, frame in frames:
        run(frame)
    times: dict[str, list[float]] = {"all": [], "line": [], "marker": []}
    for i in range(n):
        kind, frame = frames[i % len(frames)]
        t0 = time.perf_counter_ns()
        run(frame)
        dt = (time.perf_counter_ns() - t0) / 1000.0
        times["all"].append(dt)
        times[kind].append(dt)
    return times


def hough(width: int) -> Callable[[Frame], object]:
    """OpenCV's classic line detector on the same frame: grey, Canny, probabilistic Hough."""
    s = width / 160

    def run(frame: Frame) -> object:
        grey = cv2.cvtColor(frame, cv2.COLOR_RGB2GRAY)
        edges = cv2.Canny(grey, 50, 150)
        return cv2.HoughLinesP(
            edges,
            1,
            math.pi / 180,
            threshold=round(30 * s),
            minLineLength=round(20 * s),
            maxLineGap=round(5 * s),
        )

    return run


def stats(values: list[float]) -> dict[str, float]:
    return {
        "median_us": float(np.median(values)),
        "p99_us": float(np.percentile(values, 99)),
    }


def bench(n: int, preset_name: str, kernels: str = "compiled") -> dict[str, Any]:
    cv2.setNumThreads(1)
    kernel_set = opencv() if kernels == "opencv" else compiled()
    report: dict[str, Any] = {
        "frames": n,
        "preset": preset_name,
        "kernels": kernels,
        "opencv": cv2.__version__,
        "cv2_threads": cv2.getNumThreads(),
        "sizes": {},
    }
    for width, height in SIZES:
        frames = make_frames(width, height)
        ips = ImageProcessor(preset(preset_name).ips, width, height, kernel_set)
        ips_t = time_per_frame(frames, n, functools.partial(ips.process, detect_marker=True))
        hough_t = time_per_frame(frames, n, hough(width))
        ips_s, hough_s = stats(ips_t["all"]), stats(hough_t["all"])
        report["sizes"][f"{width}x{height}"] = {
            "ips": ips_s,
            "ips_line_frames": stats(ips_t["line"]),
            "ips_marker_frames": stats(ips_t["marker"]),
            "canny_hough": hough_s,
            "ratio_ips_to_hough": ips_s["median_us"] / hough_s["median_us"],
            "target_median_us": TARGET_US[width],
            "meets_target": ips_s["median_us"] <= TARGET_US[width],
        }
    return report


def print_table(report: dict[str, Any]) -> None:
    print(
        f"IPS (preset {report['preset']}, marker on, {report['kernels']} kernels) vs "
        "Canny+HoughLinesP; "
        f"OpenCV {report['opencv']}, {report['cv2_threads']} thread, {report['frames']} frames"
    )
    head = "size       IPS med   p99 | line  marker | Hough med   p99 | IPS/Hough | target"
    print(head)
    for size, r in report["sizes"].items():
        ok = "met" if r["meets_target"] else "MISSED"
        print(
            f"{size:9s} {r['ips']['median_us']:7.0f} {r['ips']['p99_us']:5.0f} | "
            f"{r['ips_line_frames']['median_us']:4.0f} {r['ips_marker_frames']['median_us']:7.0f}"
            f" | {r['canny_hough']['median_us']:9.0f} {r['canny_hough']['p99_us']:5.0f} | "
            f"{r['ratio_ips_to_hough']:9.2f} | {r['target_median_us']:.0f} us {ok}"
        )
    print("(microseconds per frame; line/marker = IPS medians over those frame kinds)")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="redline-bench-ips",
                                     description=(__doc__ or "").split("\n\n")[0])
    parser.add_argument(
        "--frames", type=int, default=2000, help="timed frames per size (default: %(default)s)"
    )
    parser.add_argument(
        "--preset",
        choices=sorted(PRESETS),
        default="paper",
        help="IPS parameters (default: %(default)s)",
    )
    parser.add_argument("--kernels", choices=("compiled", "opencv"), default="compiled",
                        help="the IPS's kernel set: numba's (lockstep) or OpenCV's (companion "
                             "run; docs/design.md, 'Two kernel sets'; default: %(default)s)")
    parser.add_argument("--json", action="store_true", help="print the report as JSON")
    args = parser.parse_args(argv)
    if args.frames < 1:
        parser.error("--frames must be >= 1")
    report = bench(args.frames, args.preset, args.kernels)
    if args.json:
        json.dump(report, sys.stdout, indent=2)
        print()
    else:
        print_table(report)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
