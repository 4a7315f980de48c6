"""The companion's footprint over a whole flight: peak resident memory, CPU time per frame and
start-up to the first frame processed, against a Raspberry Pi 4's budget.

Flies the track over MAVLink with ``simbridge serve`` and ``companion run`` as separate
processes (as a vehicle's companion computer runs it) and measures the companion process:

- peak resident memory: the kernel's high-water mark of its resident set (``VmHWM`` of
  ``/proc/PID/status``, read every 50 ms until it exits; not ``ru_maxrss``, which also counts
  the pages of the process that forked it, before its exec: a test runner's hundreds of MB);
- CPU time per frame: its user + system CPU time from the first frame processed to its exit,
  divided by the frames it processed (and the whole run's CPU time too);
- start-up: from starting the process to the first frame processed (the core's first decision,
  made in the same loop tick as the first frame, logged as ``mission - -> TAKEOFF``): the
  imports, the IPS's compiled kernels loading, connecting, finding the camera, arming.

    redline-bench-footprint [--track NAME_OR_CSV] [--driver pymavlink|mavsdk] [--json]
        [-- COMPANION_OPTIONS...]
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import IO, Any

from redline_tools.bench.realtime import free_port, served

BUDGET_MB = 150.0  # a Raspberry Pi 4 companion's share (README, "Footprint")
_FIRST_DECISION = "mission - -> "  # companion/runtime/flight.py logs the first state change
_TICKS = os.sysconf("SC_CLK_TCK")


def _cpu_s(pid: int) -> float | None:
    """User + system CPU seconds of ``pid`` so far (``/proc/PID/stat``)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / _TICKS  # utime, stime: fields 14 and 15


def _hwm_mb(pid: int) -> float | None:
    """The resident set's high-water mark of ``pid`` (MB), None once it has exited."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return None
    for line in status.splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024  # kB
    return None  # a zombie: its memory is gone


class _Watch:
    """Reads the companion's log; notes when (and at which CPU time) the first frame was
    processed."""

    def __init__(self, proc: subprocess.Popen[str], started: float) -> None:
        self.proc = proc
        self.started = started
        self.first_frame_s: float | None = None  # after the start
        self.cpu_at_first_frame_s: float | None = None
        self.flight_wall_s: float | None = None  # from the first frame to the end of the log
        self.lines: list[str] = []
        self.peak_rss_mb: float | None = None
        assert proc.stderr is not None
        self._thread = threading.Thread(target=self._read, args=(proc.stderr,), daemon=True)
        self._thread.start()
        self._sampler = threading.Thread(target=self._sample, daemon=True)
        self._sampler.start()

    def _sample(self) -> None:
        while (mb := _hwm_mb(self.proc.pid)) is not None:  # not poll(): wait4 reaps it
            self.peak_rss_mb = mb
            time.sleep(0.05)

    def _read(self, stream: IO[str]) -> None:
        for line in stream:
            self.lines.append(line)
            if self.first_frame_s is None and _FIRST_DECISION in line:
                self.cpu_at_first_frame_s = _cpu_s(self.proc.pid)
                stamp = dt.datetime.strptime(line[:23], "%Y-%m-%d %H:%M:%S,%f").timestamp()
                self.first_frame_s = stamp - self.started

    def join(self) -> None:
        self._thread.join(timeout=10)
        self._sampler.join(timeout=10)
        if self.first_frame_s is not None:
            self.flight_wall_s = time.time() - self.started - self.first_frame_s


def measure(track: str, driver: str, extra: list[str]) -> dict[str, Any] | None:
    """One flight; the companion's figures (None, its log on stderr, if it did not land)."""
    port, video = free_port(socket.SOCK_DGRAM), free_port()
    with tempfile.TemporaryDirectory() as tmp:
        summary = Path(tmp) / "summary.json"
        with served(track, port, video):
            print("flying on the wall clock...", file=sys.stderr)
            started = time.time()
            proc = subprocess.Popen(
                [sys.executable, "-m", "companion.cli", "run", "--connect",
                 f"udpin:127.0.0.1:{port}", "--driver", driver, "--log", str(Path(tmp) / "log"),
                 "--summary-json", str(summary), *extra],
                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            watch = _Watch(proc, started)
            _, status, usage = os.wait4(proc.pid, 0)
            proc.returncode = os.waitstatus_to_exitcode(status)
            watch.join()
        if not summary.exists() or watch.first_frame_s is None:
            print(f"companion run failed (exit {proc.returncode}):\n"
                  f"{''.join(watch.lines[-30:])}", file=sys.stderr)
            return None
        data = json.loads(summary.read_text())
    cpu = usage.ru_utime + usage.ru_stime
    frames = int(data.get("frames") or 0)
    flight_cpu = cpu - (watch.cpu_at_first_frame_s or 0.0)
    return {
        "exit_code": proc.returncode,
        "driver": driver,
        "frames": frames,
        "mission_time_s": data.get("mission_time_s"),
        "peak_rss_mb": watch.peak_rss_mb,
        "budget_mb": BUDGET_MB,
        "cpu_total_s": cpu,
        "cpu_flight_s": flight_cpu,
        "cpu_per_frame_ms": 1e3 * flight_cpu / frames if frames else None,
        "cpu_share_of_one_core": flight_cpu / watch.flight_wall_s if watch.flight_wall_s else None,
        "startup_to_first_frame_s": watch.first_frame_s,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="redline-bench-footprint",
                                 description=(__doc__ or "").split("\n\n")[0])
    ap.add_argument("--track", default="mathworks_default",
                    help="track flown (default: %(default)s, about 25 s of wall clock)")
    ap.add_argument("--driver", default="pymavlink", choices=("pymavlink", "mavsdk"),
                    help="companion's vehicle link (default: %(default)s)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("companion", nargs="*", metavar="COMPANION_OPTIONS",
                    help="more options of companion run, after --, e.g. -- --view 8080")
    args = ap.parse_args(argv)
    result = measure(args.track, args.driver, args.companion)
    if result is None:
        return 1
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(f"{args.track} over MAVLink ({args.driver}), exit {result['exit_code']}, "
              f"{result['frames']} frames")
        print(f"peak resident memory: {result['peak_rss_mb']:.1f} MB "
              f"(budget {BUDGET_MB:.0f} MB)")
        print(f"CPU time per frame: {result['cpu_per_frame_ms']:.2f} ms "
              f"({result['cpu_flight_s']:.2f} s from the first frame on; "
              f"{result['cpu_total_s']:.2f} s in all); "
              f"{100 * (result['cpu_share_of_one_core'] or 0):.0f} % of one core while flying")
        print(f"start-up to first frame processed: {result['startup_to_first_frame_s']:.2f} s")
    ok = result["exit_code"] == 0 and result["peak_rss_mb"] <= BUDGET_MB
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
