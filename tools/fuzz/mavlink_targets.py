"""The MAVLink fuzz targets: random datagrams, then well-formed MAVLink 2 packets, into a
companion link flying a real ``simbridge serve`` (target companion-link) or into that
``serve`` process (target simbridge-serve), both on real UDP sockets on 127.0.0.1.

A :class:`~companion.adapters.pymavlink_link.PymavlinkLink` connects through the
:class:`~redline_tools.fuzz.relay.Relay`, takes off and streams a hold setpoint built from its
own telemetry at 20 Hz (so a non-finite value it let through would be sent), while the fuzz
goes in at ``rate_hz``. Afterwards both ends must still be alive: the link's telemetry fresh
and the vehicle's heartbeats flowing (never a gap over 3 s, MAVLink's link-loss timeout).
"""

from __future__ import annotations

import logging
import random
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from pymavlink.dialects.v20 import all as mav_all
from pymavlink.dialects.v20 import ardupilotmega as mav_apm

from companion.adapters.pymavlink_connection import COMPANION_COMPID
from companion.adapters.pymavlink_link import PymavlinkLink
from companion.adapters.vehicle_link import HEARTBEAT_TIMEOUT_S, LinkError
from companion.core.types import Setpoint

from .counts import Counts, Progress, reason
from .packets import PacketMaker
from .relay import VEHICLE, Relay, ServeProcess


@dataclass(frozen=True)
class FlightParams:
    """The flight the fuzz is sent into."""

    rate_hz: float = 3000.0  # ours: inputs per second, well under what both receivers read
    altitude_m: float = 1.1  # the missions' flight height (README, "Fly")
    setpoint_period_s: float = 0.05  # 20 Hz, as MAVSDK streams setpoints
    offboard_after_s: float = 1.5  # PX4 wants > 2 Hz of setpoints for 1 s before OFFBOARD
    ready_timeout_s: float = 30.0  # connect, position/attitude/home, take-off each
    settle_s: float = 1.0  # ours: after the fuzz, before the liveness checks


class FuzzSetupError(RuntimeError):
    """The flight to fuzz never started (not a finding: the vehicle or the machine)."""


class _Watch(logging.Handler):
    """Tallies the companion's errors (its drops it counts itself: ``dropped_input``)."""

    def __init__(self, counts: Counts) -> None:
        super().__init__(logging.ERROR)
        self.counts = counts

    def emit(self, record: logging.LogRecord) -> None:
        self.counts.errors["companion: " + reason(record.getMessage())] += 1


def companion_link(seed: int, count: int, workdir: Path,
                   params: FlightParams = FlightParams()) -> Counts:
    """``count`` datagrams and ``count`` packets into the companion's receive path."""
    return _fuzz("companion-link", seed, count, workdir, params, to_serve=False)


def simbridge_serve(seed: int, count: int, workdir: Path,
                    params: FlightParams = FlightParams()) -> Counts:
    """``count`` datagrams and ``count`` packets into ``simbridge serve``."""
    return _fuzz("simbridge-serve", seed, count, workdir, params, to_serve=True)


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _fuzz(target: str, seed: int, count: int, workdir: Path, params: FlightParams,
          to_serve: bool) -> Counts:
    counts = Counts(target)
    relay = Relay()
    companion_port = free_udp_port()
    serve = ServeProcess(relay.port, workdir / "simbridge.log", seed)
    relay.start(companion_port)
    link = PymavlinkLink(f"udpin:127.0.0.1:{companion_port}")
    watch = _Watch(counts)
    previous_hook = threading.excepthook

    def crashed(args: threading.ExceptHookArgs) -> None:
        thread = args.thread.name if args.thread else "?"
        counts.crashes[f"thread {thread}: {args.exc_type.__name__}: {args.exc_value}"] += 1

    threading.excepthook = crashed
    streamer = _Streamer(link, counts, params)
    try:
        _take_off(link, params)
        logging.getLogger("companion").addHandler(watch)
        streamer.start()
        time.sleep(params.offboard_after_s)
        link.start_offboard()
        dialect, own, aim = ((mav_all, (VEHICLE[0], COMPANION_COMPID), VEHICLE) if to_serve
                             else (mav_apm, VEHICLE, (VEHICLE[0], COMPANION_COMPID)))
        send = relay.to_serve if to_serve else relay.to_companion
        relay.watch_gaps = True
        send_fuzz(counts, PacketMaker(random.Random(seed), dialect, own, aim), count, send,
                  params.rate_hz, alive=lambda: serve.alive)
        time.sleep(params.settle_s)
        relay.watch_gaps = False
        _check_alive(counts, link, relay, serve, telemetry=not to_serve)
        counts.dropped.update({f"companion: {why}": n for why, n in link.dropped_input().items()
                               if n})
        counts.notes.append(f"vehicle at the end: {link.flight_mode}, "
                            f"{'armed' if link.armed else 'disarmed'}")
    except LinkError as exc:
        raise FuzzSetupError(f"the flight to fuzz did not start: {exc}") from None
    finally:
        streamer.stop()
        logging.getLogger("companion").removeHandler(watch)
        threading.excepthook = previous_hook
        link.close()
        relay.stop()
        code = serve.stop()
    _serve_findings(counts, serve, code, relay)
    return counts


def _take_off(link: PymavlinkLink, params: FlightParams) -> None:
    link.connect(params.ready_timeout_s)
    link.wait_ready(params.ready_timeout_s)
    link.arm()
    link.takeoff(params.altitude_m)
    deadline = time.monotonic() + params.ready_timeout_s
    while time.monotonic() < deadline:
        sample = link.telemetry()
        if sample is not None and sample.telemetry.height_m > 0.8 * params.altitude_m:
            return
        time.sleep(0.1)
    raise FuzzSetupError(f"no take-off to {params.altitude_m} m within "
                         f"{params.ready_timeout_s:.0f} s")


class _Streamer:
    """Sends a hold setpoint from the link's own telemetry at 20 Hz; checks that telemetry."""

    def __init__(self, link: PymavlinkLink, counts: Counts, params: FlightParams) -> None:
        self.link, self.counts, self.params = link, counts, params
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="fuzz-setpoints", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)

    def _loop(self) -> None:
        while not self._stop.wait(self.params.setpoint_period_s):
            sample = self.link.telemetry()
            if sample is None:
                continue
            tel = sample.telemetry
            if not tel.is_finite():
                self.counts.non_finite["telemetry held by the companion link"] += 1
            n, e, _ = tel.position_ned_m
            try:
                self.link.send_setpoint(Setpoint(n, e, -self.params.altitude_m, tel.yaw_rad))
            except LinkError as exc:
                self.counts.errors[f"send_setpoint: {reason(str(exc))}"] += 1


def send_fuzz(counts: Counts, maker: PacketMaker, count: int, send: Callable[[bytes], None],
              rate_hz: float, first: int = 0, alive: Callable[[], bool] = lambda: True) -> int:
    """Inputs ``first`` up to ``2 * count`` (``count`` datagrams, then ``count`` packets) at
    ``rate_hz``, until ``alive()`` (asked every 100) is False; the index reached."""
    progress = Progress(counts.target, 2 * count)
    start = time.monotonic()
    for i in range(first, 2 * count):
        kind = "random datagrams" if i < count else "MAVLink 2 packets"
        data = maker.datagram() if i < count else maker.packet()[1]
        send(data)
        counts.sent[kind] += 1
        if i % 100 == 99:
            progress(i + 1)
            time.sleep(max(0.0, start + (i + 1 - first) / rate_hz - time.monotonic()))
            if not alive():
                return i + 1
    return 2 * count


def _check_alive(counts: Counts, link: PymavlinkLink, relay: Relay, serve: ServeProcess,
                 telemetry: bool) -> None:
    """The vehicle's heartbeats flow; with ``telemetry``, the link still takes in positions.
    (Fuzzed into serve, a SET_MESSAGE_INTERVAL may have stopped the position stream, as on a
    real autopilot: a note, not a hang.)"""
    now = time.monotonic()
    sample = link.telemetry()
    if sample is None or now - sample.t_s > HEARTBEAT_TIMEOUT_S:
        if telemetry:
            counts.hangs["the companion link's telemetry stopped"] += 1
        else:
            counts.notes.append("the vehicle's position stream stopped (a fuzzed command "
                                "can turn it off)")
    try:
        link.ensure_alive()
    except LinkError as exc:
        counts.hangs[f"companion link: {reason(str(exc))}"] += 1
    if relay.heartbeat_s is None or now - relay.heartbeat_s > HEARTBEAT_TIMEOUT_S:
        counts.hangs["the vehicle's heartbeats stopped"] += 1
    if relay.max_heartbeat_gap_s > HEARTBEAT_TIMEOUT_S:
        counts.hangs[f"a {relay.max_heartbeat_gap_s:.1f} s gap in the vehicle's heartbeats"] += 1
    counts.notes.append(f"longest gap between the vehicle's heartbeats while fuzzed: "
                        f"{relay.max_heartbeat_gap_s:.2f} s")
    if not serve.alive:
        counts.crashes["simbridge serve exited"] += 1


def _serve_findings(counts: Counts, serve: ServeProcess, code: int, relay: Relay) -> None:
    counts.seen.update(relay.seen)
    counts.non_finite.update(relay.non_finite)
    for line, n in serve.log_lines().items():
        if line == "Traceback":
            counts.crashes["simbridge serve logged a traceback"] += n
        elif line.startswith("ERROR "):
            counts.errors["serve: " + line[6:]] += n
        else:
            counts.dropped["serve: " + line] += n
    if code not in (0, -15):  # SIGTERM, as stop() sends it
        counts.crashes[f"simbridge serve ended with exit code {code}"] += 1
    closing = [line for line in serve.log.read_text(errors="replace").splitlines()
               if "closed:" in line]
    counts.notes += [line.split(": ", 1)[-1] for line in closing]
