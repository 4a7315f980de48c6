"""The companion's reaction to trouble, with real processes: what it does, says, and exits with.

Each fault is one a user meets: nothing on the port, a setpoint stream too slow for PX4's
OFFBOARD rule, the companion stalling past PX4's setpoint-loss timeout, the camera stream
stopping, a line that ends with no marker, and Ctrl-C.
"""

from __future__ import annotations

import os
import signal
import socket
import threading
import time
import urllib.request
from collections.abc import Iterator
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import pytest

from tests.support.flights import Processes
from tests.support.ports import free_port
from tests.support.processes import wait_for_line

# Exit codes of companion.runtime.outcome.ExitCode, spelled out: they are the CLI's contract.
NO_VEHICLE, OFFBOARD_REJECTED, LEFT_OFFBOARD, LINE_LOST, FRAMES_STOPPED = 3, 7, 8, 9, 10
INTERRUPTED = 130
IN_OFFBOARD = "phase PRESTREAM -> OFFBOARD"  # the companion's log line once it flies the line


def _landed(summary: dict[str, object]) -> bool:
    return summary.get("touchdown_ne_m") is not None


@pytest.mark.realtime
def test_no_heartbeat_exits_3_naming_the_connection(procs: Processes) -> None:
    conn = f"udpin:127.0.0.1:{free_port(socket.SOCK_DGRAM)}"
    t0 = time.monotonic()
    run = procs.run_companion("--connect", conn, "--connect-timeout", "1", timeout_s=20)
    assert run.returncode == NO_VEHICLE, run.log()
    assert f"no autopilot heartbeat on {conn!r}" in run.stdout
    assert "14540" in run.stdout  # says where PX4 SITL sends
    assert time.monotonic() - t0 < 10


@pytest.mark.realtime
def test_offboard_refused_for_a_slow_stream_lands_and_exits_7(procs: Processes) -> None:
    sim = procs.start_sim(procs.track(), "px4")
    run = procs.run_companion("--connect", sim.connect, "--setpoint-rate", "1.5")
    assert run.returncode == OFFBOARD_REJECTED, f"{run.stdout}\n{run.log()}"
    assert "OFFBOARD refused: TEMPORARILY_REJECTED" in run.stdout
    assert "autopilot says: 'Offboard refused" in run.stdout  # PX4's STATUSTEXT, passed on
    assert _landed(run.summary), "the companion must land the vehicle it took off"


@pytest.mark.realtime
def test_setpoint_loss_failsafe_companion_lets_go_and_exits_8(procs: Processes) -> None:
    sim = procs.start_sim(procs.track(), "px4")
    proc, out, err, summary = procs.start_companion("--connect", sim.connect)
    wait_for_line(err, IN_OFFBOARD, proc)
    os.kill(proc.pid, signal.SIGSTOP)  # the companion stalls: no setpoints for 1.8 s
    time.sleep(1.8)  # > COM_OF_LOSS_T = 1 s
    os.kill(proc.pid, signal.SIGCONT)
    run = procs.finish(proc, out, err, summary, timeout_s=20)
    assert run.returncode == LEFT_OFFBOARD, f"{run.stdout}\n{run.log()}\n{sim.log()}"
    assert "left offboard control (now AUTO.LOITER)" in run.stdout
    assert "stopped commanding" in run.stdout
    assert "stalled" in run.log()


class _Relay(ThreadingHTTPServer):
    """Relays an MJPEG stream while ``flowing`` is set; afterwards holds clients silent."""

    daemon_threads = True

    def __init__(self, upstream: str) -> None:
        super().__init__(("127.0.0.1", 0), _RelayHandler)
        self.upstream = upstream
        self.flowing = threading.Event()
        self.flowing.set()
        self.closing = threading.Event()

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.server_address[1]}/stream.mjpg"


class _RelayHandler(BaseHTTPRequestHandler):
    server: _Relay

    def do_GET(self) -> None:
        relay = self.server
        if not relay.flowing.is_set():  # the camera is gone
            relay.closing.wait(10)
            return
        with urllib.request.urlopen(relay.upstream, timeout=5) as up:
            self.send_response(200)
            self.send_header("Content-Type", up.headers["Content-Type"])
            self.end_headers()
            while relay.flowing.is_set():
                chunk = up.read1(4096)
                if not chunk:
                    return
                self.wfile.write(chunk)
        relay.closing.wait(10)  # keep the connection open, silent: a stalled camera

    def log_message(self, format: str, *args: object) -> None:
        pass


@pytest.fixture
def relay_factory() -> Iterator[list[_Relay]]:
    relays: list[_Relay] = []
    yield relays
    for r in relays:
        r.closing.set()
        r.shutdown()
        r.server_close()


@pytest.mark.realtime
def test_frames_stopping_holds_then_lands_and_exits_10(procs: Processes,
                                                       relay_factory: list[_Relay]) -> None:
    sim = procs.start_sim(procs.track(), "px4")
    relay = _Relay(sim.video_url)
    relay_factory.append(relay)
    threading.Thread(target=relay.serve_forever, daemon=True).start()
    proc, out, err, summary = procs.start_companion("--connect", sim.connect,
                                                    "--camera", relay.url)
    wait_for_line(err, IN_OFFBOARD, proc)
    relay.flowing.clear()
    run = procs.finish(proc, out, err, summary, timeout_s=30)
    assert run.returncode == FRAMES_STOPPED, f"{run.stdout}\n{run.log()}"
    assert "camera frames stopped; landing after the hold" in run.stdout
    assert "mission FOLLOWING -> HOLDING (camera frames stopped)" in run.log()
    assert _landed(run.summary)


LINE_WITHOUT_MARKER_CSV = """\
# a 0.4 m line; the marker lies 1 m beside its end, out of the camera's view
strip_start,0.02,0.00,0.10
strip_end,0.40,0.00,0.10
marker,0.40,1.40,0.20
"""


@pytest.mark.realtime
def test_line_lost_with_no_marker_holds_then_lands_and_exits_9(procs: Processes) -> None:
    sim = procs.start_sim(procs.track(LINE_WITHOUT_MARKER_CSV, "dead_end"), "px4")
    run = procs.run_companion("--connect", sim.connect, "--max-time", "30", timeout_s=60)
    assert run.returncode == LINE_LOST, f"{run.stdout}\n{run.log()}"
    assert "line lost with no marker in view; landing after the hold" in run.stdout
    assert _landed(run.summary)
    n, _ = run.summary["touchdown_ne_m"]
    assert 0.1 < n < 0.7, "held where the line end left the search ring, then landed"


@pytest.mark.realtime
def test_ctrl_c_lands_and_exits_130(procs: Processes) -> None:
    sim = procs.start_sim(procs.track(), "px4")
    proc, out, err, summary = procs.start_companion("--connect", sim.connect)
    wait_for_line(err, IN_OFFBOARD, proc)
    proc.send_signal(signal.SIGINT)
    run = procs.finish(proc, out, err, summary, timeout_s=20)
    assert run.returncode == INTERRUPTED, f"{run.stdout}\n{run.log()}"
    assert "interrupted (Ctrl-C); landed" in run.stdout
    assert _landed(run.summary)
