"""Real-time path: frame-to-setpoint latency and setpoint-stream jitter over real MAVLink.

Starts `simbridge serve` (PX4 persona) and `companion run` as two processes on 127.0.0.1,
flies the track once on the wall clock and prints what the companion measured: the time from a
frame's arrival to the first setpoint planned on it leaving (median, p99), and the intervals of
the setpoint stream (mean, standard deviation, max).

    redline-bench-realtime [--track NAME_OR_CSV] [--driver pymavlink|mavsdk] [--json]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any


def free_port(kind: int = socket.SOCK_STREAM) -> int:
    """A port on 127.0.0.1 nothing is bound to now."""
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextlib.contextmanager
def served(track: str, port: int, video: int) -> Iterator[subprocess.Popen[bytes]]:
    """``simbridge serve`` (PX4 persona) flying ``track``, sending MAVLink to udp ``port`` and
    video on ``video``: up once its video server accepts connections (30 s at most), stopped
    when the block ends."""
    sim = subprocess.Popen(
        [sys.executable, "-m", "simbridge", "serve", "--mavlink", f"udpout:127.0.0.1:{port}",
         "--no-gcs", "--video-port", str(video), "--track", track],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            try:
                socket.create_connection(("127.0.0.1", video), timeout=0.2).close()
                break
            except OSError:
                time.sleep(0.1)
        yield sim
    finally:
        sim.terminate()
        sim.wait(timeout=10)


def fly(track: str, driver: str = "pymavlink", companion_args: tuple[str, ...] = ()
        ) -> dict[str, Any] | None:
    """One flight of ``simbridge serve`` + ``companion run COMPANION_ARGS`` on 127.0.0.1; what
    the companion measured (None, with its log on stderr, if it wrote no summary)."""
    port, video = free_port(socket.SOCK_DGRAM), free_port(socket.SOCK_STREAM)
    with tempfile.TemporaryDirectory() as tmp:
        summary = Path(tmp) / "summary.json"
        with served(track, port, video):
            print("flying on the wall clock...", file=sys.stderr)
            run = subprocess.run(
                [sys.executable, "-m", "companion.cli", "run", "--connect",
                 f"udpin:127.0.0.1:{port}", "--driver", driver, "--no-log",
                 "--summary-json", str(summary), *companion_args],
                capture_output=True, text=True, timeout=300)
        if not summary.exists():
            print(f"companion run failed (exit {run.returncode}):\n{run.stderr[-2000:]}",
                  file=sys.stderr)
            return None
        data = json.loads(summary.read_text())
    s = data.get("stream", {})
    return {
        "exit_code": run.returncode,
        "mission_time_s": data.get("mission_time_s"),
        "frames": data.get("frames"),
        "frame_to_setpoint_median_ms": 1e3 * s["frame_to_setpoint_median_s"],
        "frame_to_setpoint_p99_ms": 1e3 * s["frame_to_setpoint_p99_s"],
        "setpoint_interval_mean_ms": 1e3 * s["setpoint_interval_mean_s"],
        "setpoint_interval_std_ms": 1e3 * s["setpoint_interval_std_s"],
        "setpoint_interval_max_ms": 1e3 * s["setpoint_interval_max_s"],
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="redline-bench-realtime",
                                 description=(__doc__ or "").split("\n\n")[0])
    ap.add_argument("--track", default="mathworks_default",
                    help="track flown (default: %(default)s, about 40 s of wall clock)")
    ap.add_argument("--driver", default="pymavlink", choices=("pymavlink", "mavsdk"),
                    help="companion's vehicle link (default: %(default)s)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args(argv)
    result = fly(args.track, args.driver)
    if result is None:
        return 1
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(f"{args.track} over MAVLink ({args.driver}), exit {result['exit_code']}, "
              f"{result['frames']} frames")
        print(f"frame-to-setpoint latency: median {result['frame_to_setpoint_median_ms']:.1f} ms,"
              f" p99 {result['frame_to_setpoint_p99_ms']:.1f} ms")
        print(f"setpoint stream: interval mean {result['setpoint_interval_mean_ms']:.2f} ms, "
              f"std {result['setpoint_interval_std_ms']:.2f} ms, "
              f"max {result['setpoint_interval_max_ms']:.2f} ms")
    return 0 if result["exit_code"] == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
