"""The live view's cost to the flight: frame-to-setpoint latency with the view open and closed.

Flies the track over MAVLink (``simbridge serve`` + ``companion run``, as
``redline-bench-realtime``) ``--runs`` times each way, alternating: without ``--view``, and with
``--view`` and a page reading its event stream for the whole flight (an HTTP client in this
process, reading every update as a browser does). Prints each way's median of the runs'
frame-to-setpoint medians and p99s, their ratio, and the updates per second the page got.

    redline-bench-view [--track NAME_OR_CSV] [--runs 3] [--json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import threading
import time
import urllib.request
from typing import Any

from redline_tools.bench.realtime import fly, free_port


class _Page:
    """Reads ``/events`` of a live view until the server goes away; counts updates per second."""

    def __init__(self, url: str) -> None:
        self.url = url
        self.updates: list[float] = []  # arrival times of the updates with a state
        self.frames = 0
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self) -> None:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            try:
                stream = urllib.request.urlopen(self.url + "events", timeout=10)
            except OSError:
                time.sleep(0.05)
                continue
            with stream:
                for line in stream:
                    if not line.startswith(b"data: "):
                        continue
                    update = json.loads(line[6:])
                    if update.get("state"):
                        self.updates.append(time.monotonic())
                    self.frames += "frame" in update
            return

    def join(self) -> None:
        self._thread.join(timeout=10)

    def rate_hz(self) -> float | None:
        t = self.updates
        return (len(t) - 1) / (t[-1] - t[0]) if len(t) > 1 and t[-1] > t[0] else None


def _median(runs: list[dict[str, Any]], key: str) -> float:
    return float(statistics.median(r[key] for r in runs))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="redline-bench-view",
                                 description=(__doc__ or "").split("\n\n")[0])
    ap.add_argument("--track", default="mathworks_default",
                    help="track flown (default: %(default)s, about 25 s of wall clock a flight)")
    ap.add_argument("--runs", type=int, default=3, help="flights each way (default: %(default)s)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args(argv)
    closed: list[dict[str, Any]] = []
    opened: list[dict[str, Any]] = []
    rates: list[float] = []
    for _ in range(args.runs):
        result = fly(args.track)
        if result is None or result["exit_code"] != 0:
            return 1
        closed.append(result)
        port = free_port()
        page = _Page(f"http://127.0.0.1:{port}/")
        result = fly(args.track, companion_args=("--view", str(port)))
        page.join()
        if result is None or result["exit_code"] != 0 or page.rate_hz() is None:
            return 1
        opened.append(result)
        rates.append(float(page.rate_hz() or 0.0))
    out = {
        "runs": args.runs,
        "closed_frame_to_setpoint_median_ms": _median(closed, "frame_to_setpoint_median_ms"),
        "open_frame_to_setpoint_median_ms": _median(opened, "frame_to_setpoint_median_ms"),
        "closed_frame_to_setpoint_p99_ms": _median(closed, "frame_to_setpoint_p99_ms"),
        "open_frame_to_setpoint_p99_ms": _median(opened, "frame_to_setpoint_p99_ms"),
        "view_updates_per_s": min(rates),
        "closed_runs_median_ms": [r["frame_to_setpoint_median_ms"] for r in closed],
        "open_runs_median_ms": [r["frame_to_setpoint_median_ms"] for r in opened],
    }
    out["open_over_closed"] = (out["open_frame_to_setpoint_median_ms"]
                               / out["closed_frame_to_setpoint_median_ms"])
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print(f"{args.track}, {args.runs} flights each way, frame-to-setpoint (medians of runs):")
        print(f"  view closed: median {out['closed_frame_to_setpoint_median_ms']:.2f} ms, "
              f"p99 {out['closed_frame_to_setpoint_p99_ms']:.2f} ms")
        print(f"  view open:   median {out['open_frame_to_setpoint_median_ms']:.2f} ms, "
              f"p99 {out['open_frame_to_setpoint_p99_ms']:.2f} ms "
              f"({out['open_over_closed']:.2f}x); the page got >= "
              f"{out['view_updates_per_s']:.1f} updates/s")
        print("  each run's median, closed: " + ", ".join(
            f"{v:.2f}" for v in out["closed_runs_median_ms"]) + " ms; open: " + ", ".join(
            f"{v:.2f}" for v in out["open_runs_median_ms"]) + " ms")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
