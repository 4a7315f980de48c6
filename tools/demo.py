"""``make demo``: the product flying. ``simbridge serve`` (a PX4 persona) and ``companion run``
as two processes over MAVLink on 127.0.0.1, in real time; the live view's address while it
flies, the flight's metrics (judged on the simulator's truth) and its log folder when it lands.

    redline-demo [--track NAME_OR_CSV] [--out flight-demo] [--view-port 8080]

Exit: the companion's exit code (0: landed on the marker).
"""

from __future__ import annotations

import argparse
import json
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import IO

from redline_tools.bench.realtime import free_port

_SHOWN = (" mission ", "take-off done", "touch-down", "offboard control", "WARNING", "ERROR")
_TRUTH = ("touch-down (truth)",)  # serve's metrics of the flight, logged at touch-down


def _relay(stream: IO[str], out: IO[str], keep: tuple[str, ...] | None) -> None:
    """Copy the lines of ``stream`` that hold one of ``keep`` (None: all) to ``out``, without
    the log format's time and logger name."""
    for line in stream:
        if keep is None or any(k in line for k in keep):
            out.write("  " + line.split(": ", 1)[-1] if keep else line)
            out.flush()


def _wait_listening(port: int, proc: subprocess.Popen[str], timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and proc.poll() is None:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=0.2).close()
            return True
        except OSError:
            time.sleep(0.1)
    return False


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="redline-demo", description=(__doc__ or "").split("\n\n")[0])
    ap.add_argument("--track", default="mathworks_default",
                    help="track flown (default: %(default)s, about 25 s)")
    ap.add_argument("--out", type=Path, default=Path("flight-demo"),
                    help="folder of the flight logs and metrics (default: %(default)s)")
    ap.add_argument("--view-port", type=int, default=0,
                    help="the live view's port on 127.0.0.1 (default: a free one)")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    mavlink, video = free_port(socket.SOCK_DGRAM), free_port()
    view = args.view_port or free_port()
    metrics_path = args.out / "metrics.json"
    summary_path = args.out / "summary.json"
    for stale in (metrics_path, summary_path):
        stale.unlink(missing_ok=True)
    sim = subprocess.Popen(
        [sys.executable, "-m", "simbridge", "serve", "--mavlink", f"udpout:127.0.0.1:{mavlink}",
         "--no-gcs", "--video-port", str(video), "--track", args.track,
         "--metrics-json", str(metrics_path)],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    assert sim.stderr is not None
    sim_relay = threading.Thread(target=_relay, args=(sim.stderr, sys.stdout, _TRUTH))
    sim_relay.start()
    try:
        if not _wait_listening(video, sim, 30):
            print(f"redline-demo: simbridge serve did not start (exit {sim.poll()})")
            return 1
        print(f"simbridge serve: a PX4 vehicle over the {args.track} track, MAVLink "
              f"udp {mavlink}, camera http://127.0.0.1:{video}/stream.mjpg", flush=True)
        companion = subprocess.Popen(
            [sys.executable, "-m", "companion.cli", "run", "--connect",
             f"udpin:127.0.0.1:{mavlink}", "--view", str(view), "--summary-json",
             str(summary_path.resolve())],
            cwd=args.out, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        assert companion.stdout is not None and companion.stderr is not None
        relays = [threading.Thread(target=_relay, args=(companion.stdout, sys.stdout, None)),
                  threading.Thread(target=_relay, args=(companion.stderr, sys.stdout, _SHOWN))]
        for relay in relays:
            relay.start()
        print(f"companion run: open the live view at http://127.0.0.1:{view}/ while it flies",
              flush=True)
        code = companion.wait()
        for relay in relays:
            relay.join(timeout=5)
    finally:
        sim.send_signal(signal.SIGTERM)  # serve writes the metrics as it stops
        try:
            sim.wait(timeout=15)
        except subprocess.TimeoutExpired:
            sim.kill()
            sim.wait()
        sim_relay.join(timeout=5)
    if metrics_path.exists():
        print(f"metrics: {metrics_path} (simbridge serve --metrics-json)")
    if summary_path.exists():
        log_dir = json.loads(summary_path.read_text()).get("log_dir")
        print(f"flight log: {log_dir}  (companion replay {log_dir}; redline-plot-flight "
              f"{log_dir} --track {args.track} --out flight.png)")
    return code


if __name__ == "__main__":
    raise SystemExit(main())
