"""The companion-run fuzz target: random datagrams, then well-formed MAVLink 2 packets from other
systems, into a real ``companion run`` process flying a real ``simbridge serve`` (with its
camera) over UDP on 127.0.0.1, through the :class:`~redline_tools.fuzz.relay.Relay`.

The fuzz starts once the companion streams setpoints (it is in offboard, following the line)
and goes on until the flight ends; then the next flight, a fresh ``serve`` and ``companion run``,
takes the rest. The packets come from every system id but the vehicle's, with any message id
and payload, half of them addressed to the companion: it must ignore them all, never send a
setpoint that is not finite, never print a traceback, and end each flight with its own exit
code (0: landed on the marker). Forged packets from the vehicle's own ids are the
companion-link target's: a forged HEARTBEAT showing another mode rightly ends a flight (exit 8,
left offboard), and MAVLink 2 signing is the answer to them (README, "Trouble").
"""

from __future__ import annotations

import random
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from pymavlink.dialects.v20 import ardupilotmega as mav_apm

from companion.adapters.pymavlink_connection import COMPANION_COMPID

from .counts import Counts
from .mavlink_targets import FuzzSetupError, free_udp_port, send_fuzz
from .packets import PacketMaker
from .relay import VEHICLE, Relay, ServeProcess

_SETPOINTS = "SET_POSITION_TARGET_LOCAL_NED sent by the companion"


@dataclass(frozen=True)
class RunParams:
    """The flights the fuzz is sent into."""

    rate_hz: float = 3000.0  # ours: as the companion-link target
    offboard_timeout_s: float = 60.0  # serve start, connect, take-off, offboard (about 15 s)
    flight_timeout_s: float = 180.0  # ours: the default track flies in about 40 s
    max_flights: int = 10  # ours: a flight takes about 90,000 inputs at 3000 /s
    track: str = "mathworks_default"  # simbridge serve --track: the default track


def companion_run(seed: int, count: int, workdir: Path, params: RunParams = RunParams()) -> Counts:
    """``count`` datagrams and ``count`` packets into ``companion run`` processes."""
    counts = Counts("companion-run")
    maker = PacketMaker(random.Random(seed), mav_apm, VEHICLE, (VEHICLE[0], COMPANION_COMPID),
                        own_share=0.0)
    sent = 0
    for flight in range(params.max_flights):
        if sent >= 2 * count:
            break
        sent = _flight(counts, maker, count, sent, workdir / f"flight-{flight}", seed, params)
    if sent < 2 * count:
        counts.notes.append(f"{params.max_flights} flights took only {sent} inputs")
    return counts


def _flight(counts: Counts, maker: PacketMaker, count: int, first: int, folder: Path,
            seed: int, params: RunParams) -> int:
    folder.mkdir(parents=True)
    relay = Relay()
    port = free_udp_port()
    serve = ServeProcess(relay.port, folder / "simbridge.log", seed, video=True,
                         track=params.track)
    relay.start(port)
    log = folder / "companion.log"
    with log.open("wb") as out:
        companion = subprocess.Popen(
            [sys.executable, "-m", "companion.cli", "run", "--connect", f"udpin:127.0.0.1:{port}",
             "--no-log"], stdout=out, stderr=subprocess.STDOUT, cwd=folder)
    try:
        deadline = time.monotonic() + params.offboard_timeout_s
        while relay.seen[_SETPOINTS] < 50:
            if companion.poll() is not None or time.monotonic() > deadline:
                raise FuzzSetupError(f"companion run never streamed setpoints:\n{_tail(log)}")
            time.sleep(0.1)
        reached = send_fuzz(counts, maker, count, relay.to_companion, params.rate_hz, first,
                            alive=lambda: companion.poll() is None)
        try:
            code = companion.wait(timeout=params.flight_timeout_s)
        except subprocess.TimeoutExpired:
            counts.hangs["companion run still flying after the flight timeout"] += 1
            companion.kill()
            code = companion.wait()
    finally:
        if companion.poll() is None:
            companion.kill()
            companion.wait()
        relay.stop()
        serve.stop()
    _findings(counts, log, code, relay)
    return reached


def _findings(counts: Counts, log: Path, code: int, relay: Relay) -> None:
    text = log.read_text(errors="replace")
    counts.seen.update(relay.seen)
    counts.non_finite.update(relay.non_finite)
    if "Traceback" in text:
        counts.crashes["companion run printed a traceback"] += 1
    if code == 1:  # ERROR: "a bug: the log has the traceback"
        counts.crashes["companion run ended with exit 1 (ERROR)"] += 1
    summary = [line for line in text.splitlines() if line.startswith("companion: ")]
    counts.seen[f"flights ended with exit {code}"] += 1
    if summary:
        counts.notes.append(summary[-1][:160])


def _tail(path: Path, lines: int = 15) -> str:
    return "\n".join(path.read_text(errors="replace").splitlines()[-lines:])
