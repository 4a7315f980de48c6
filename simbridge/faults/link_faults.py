"""A seeded fault stage for one direction of a MAVLink link: loss (in bursts), delay with jitter,
duplicates, reordering, corruption that fails the CRC, and outages.

Pure: the caller hands in each packet (a UDP datagram, or one MAVLink frame cut from a TCP
stream by :mod:`simbridge.faults.framing`) with its arrival time and asks what is due at a later
time; no sockets, no clock reads, one ``random.Random`` from the seed. Times are seconds on the
caller's clock (``simbridge proxy`` starts it at 0); outages are on that clock.

Losses follow a two-state Gilbert model: packets are lost while the chain is in its bad state,
which lasts ``burst_packets`` packets on average; without ``burst_packets`` every packet is lost
independently. Delivery keeps the order packets came in (a packet is never delivered before
the one ahead of it, so jitter never reorders); ``reorder_pct`` of the packets are held back and
delivered right after the next one instead. Corruption flips one byte of the frame's payload or
CRC, so that the receiver's CRC check fails (docs/mavlink.md).
"""

from __future__ import annotations

import heapq
import math
import random
from dataclasses import dataclass, field, fields

from simbridge.faults.framing import CRC_BYTES, V1_HEADER, V1_START, V2_HEADER, V2_START

_REORDER_HOLD_S = 0.2  # ours: longest a held-back packet waits for another to overtake it


class LinkFaultsError(ValueError):
    """Fault parameters out of their range."""


@dataclass(frozen=True)
class Outage:
    """The link carries nothing from ``start_s`` for ``duration_s`` seconds."""

    start_s: float
    duration_s: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.start_s) and self.start_s >= 0):
            raise LinkFaultsError(f"outage start_s must be finite and >= 0, got {self.start_s}")
        if not (math.isfinite(self.duration_s) and self.duration_s > 0):
            raise LinkFaultsError(
                f"outage duration_s must be finite and > 0, got {self.duration_s}")

    def covers(self, t_s: float) -> bool:
        return self.start_s <= t_s < self.start_s + self.duration_s


# Defaults: a perfect link (every fault off); the figures the issue flies through are options.
@dataclass(frozen=True)
class LinkFaults:
    """What one direction of the link does to the packets it carries."""

    loss_pct: float = 0.0  # share of packets lost, 0..100
    burst_packets: float | None = None  # mean length of a loss burst (>= 1); None: independent
    delay_ms: float = 0.0  # mean one-way delay
    jitter_ms: float = 0.0  # delay spread: uniform in delay +- jitter, never below 0
    duplicate_pct: float = 0.0  # share of delivered packets delivered twice, 0..100
    reorder_pct: float = 0.0  # share held back and delivered after the next packet, 0..100
    corrupt_pct: float = 0.0  # share with one byte flipped (the CRC fails), 0..100
    outages: tuple[Outage, ...] = field(default=())

    def __post_init__(self) -> None:
        for name in ("loss_pct", "duplicate_pct", "reorder_pct", "corrupt_pct"):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0 <= value <= 100):
                raise LinkFaultsError(f"{name} must be a percentage in 0..100, got {value}")
        for name in ("delay_ms", "jitter_ms"):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0 <= value <= 3_600_000):
                raise LinkFaultsError(f"{name} must be in 0..3600000 ms, got {value}")
        burst = self.burst_packets
        if burst is not None:
            if not (math.isfinite(burst) and burst >= 1):
                raise LinkFaultsError(f"burst_packets must be >= 1, got {burst}")
            if self.loss_pct / 100 > burst / (burst + 1):
                raise LinkFaultsError(
                    f"loss_pct {self.loss_pct:g} needs bursts longer than {burst:g} packets: "
                    f"bursts of {burst:g} with at least one packet between them lose at most "
                    f"{100 * burst / (burst + 1):.1f} %")


@dataclass
class FaultStats:
    """What a stage did, for the user reading why a flight went wrong."""

    received: int = 0
    delivered: int = 0  # handed out by :meth:`LinkFaultStage.pop_due`, duplicates included
    lost: int = 0
    in_outage: int = 0
    duplicated: int = 0
    reordered: int = 0
    corrupted: int = 0

    def line(self) -> str:
        return ", ".join(f"{v} {f.name.replace('_', ' ')}" for f, v in
                         ((f, getattr(self, f.name)) for f in fields(self)))


class LinkFaultStage:
    """Applies :class:`LinkFaults` to the packets of one direction, seeded."""

    def __init__(self, faults: LinkFaults, seed: int | str = 0) -> None:
        self.faults = faults
        self.stats = FaultStats()
        self._rng = random.Random(seed)
        self._in_burst = False
        burst = faults.burst_packets
        p = faults.loss_pct / 100
        if burst is None:  # independent losses: the chain forgets its state
            self._enter_p, self._leave_p = p, 1 - p
        else:  # stationary share in the bad state p = enter / (enter + leave)
            self._leave_p = 1 / burst
            self._enter_p = p * self._leave_p / (1 - p)  # < 1: LinkFaults checks p
        self._queue: list[tuple[float, int, bytes]] = []  # (deliver_s, order, packet)
        self._order = 0
        self._last_s = -math.inf  # delivery time of the latest packet scheduled
        self._held: tuple[bytes, float] | None = None  # (packet, latest release time)

    def push(self, packet: bytes, arrival_s: float) -> None:
        """A packet that entered the link at ``arrival_s``."""
        f, rng = self.faults, self._rng
        self.stats.received += 1
        if self._in_outage(arrival_s):
            self.stats.in_outage += 1
            return
        self._in_burst = rng.random() < (1 - self._leave_p if self._in_burst else self._enter_p)
        if self._in_burst:
            self.stats.lost += 1
            return
        if f.corrupt_pct and rng.random() * 100 < f.corrupt_pct:
            packet = corrupted(packet, rng)
            self.stats.corrupted += 1
        if self._held is None and f.reorder_pct and rng.random() * 100 < f.reorder_pct:
            self.stats.reordered += 1
            self._held = (packet, arrival_s + self._delay_s() + _REORDER_HOLD_S)
            return
        copies = 2 if f.duplicate_pct and rng.random() * 100 < f.duplicate_pct else 1
        self.stats.duplicated += copies - 1
        for _ in range(copies):
            self._schedule(packet, max(arrival_s + self._delay_s(), self._last_s))
        self._release_held(self._last_s)

    def pop_due(self, now_s: float) -> list[tuple[float, bytes]]:
        """(delivery time, packet) of the packets due at ``now_s`` or before, in order."""
        if self._held is not None and self._held[1] <= now_s:
            self._release_held(self._held[1])
        due = []
        while self._queue and self._queue[0][0] <= now_s:
            deliver_s, _, packet = heapq.heappop(self._queue)
            due.append((deliver_s, packet))
        self.stats.delivered += len(due)
        return due

    def next_due_s(self) -> float | None:
        """When the next packet is due (None: nothing in flight)."""
        times = [self._queue[0][0]] if self._queue else []
        if self._held is not None:
            times.append(self._held[1])
        return min(times, default=None)

    def _delay_s(self) -> float:
        f = self.faults
        jitter = self._rng.uniform(-f.jitter_ms, f.jitter_ms) if f.jitter_ms else 0.0
        return max(0.0, f.delay_ms + jitter) / 1000

    def _in_outage(self, t_s: float) -> bool:
        return any(o.covers(t_s) for o in self.faults.outages)

    def _schedule(self, packet: bytes, deliver_s: float) -> None:
        self._last_s = deliver_s
        if self._in_outage(deliver_s):  # it would land while the link is down
            self.stats.in_outage += 1
            return
        heapq.heappush(self._queue, (deliver_s, self._order, packet))
        self._order += 1

    def _release_held(self, at_s: float) -> None:
        if self._held is not None:
            packet, _ = self._held
            self._held = None
            self._schedule(packet, max(at_s, self._last_s))


def corrupted(packet: bytes, rng: random.Random) -> bytes:
    """``packet`` with one byte flipped: in a MAVLink frame's payload or CRC (so the framing
    holds and the CRC fails; not a signature, which the CRC does not cover), anywhere in bytes
    that are not a whole frame."""
    if not packet:
        return packet
    lo, hi = 0, len(packet)
    header = {V2_START: V2_HEADER, V1_START: V1_HEADER}.get(packet[0])
    if header is not None and len(packet) > header:
        lo, hi = header, min(hi, header + packet[1] + CRC_BYTES)
    i = rng.randrange(lo, hi)
    out = bytearray(packet)
    out[i] ^= rng.randrange(1, 256)
    return bytes(out)
