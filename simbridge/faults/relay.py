"""The real-time loop of ``simbridge proxy``: bytes from each end go through that direction's
fault stage and leave by the other end when due (docs/mavlink.md, "Connection strings")."""

from __future__ import annotations

import logging
import select
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from simbridge.faults.endpoints import Endpoint
from simbridge.faults.link_faults import FaultStats, LinkFaults, LinkFaultStage

log = logging.getLogger(__name__)

_MAX_WAIT_S = 0.05  # ours: how late a stop or a tcp: reconnect is noticed


@dataclass
class Direction:
    """One way through the proxy: its stage, and the pieces nobody could be sent."""

    source: Endpoint
    sink: Endpoint
    stage: LinkFaultStage
    unsent: int = 0  # due, but nobody to take it (a udpin nobody sent to yet, no TCP client,
    # a udpout refused by ICMP: nothing listening there)

    @property
    def stats(self) -> FaultStats:
        return self.stage.stats

    def summary(self) -> str:
        return (f"{self.source.name} -> {self.sink.name}: {self.stats.line()}, "
                f"{self.unsent} unsent (no peer yet, or refused)")


@dataclass
class Relay:
    """Both directions between ``a`` and ``b``, each with its own stage seeded from ``seed``."""

    a: Endpoint
    b: Endpoint
    faults: LinkFaults
    seed: int | str = 0
    clock: Callable[[], float] = time.monotonic
    directions: list[Direction] = field(init=False)

    def __post_init__(self) -> None:
        self.directions = [
            Direction(self.a, self.b, LinkFaultStage(self.faults, f"{self.seed}:a->b")),
            Direction(self.b, self.a, LinkFaultStage(self.faults, f"{self.seed}:b->a")),
        ]

    def run(self, stop: threading.Event, duration_s: float | None = None) -> float:
        """Relay until ``stop`` is set or ``duration_s`` passed; returns the seconds it ran.
        Times handed to the stages start at 0 when this starts (outages count from it)."""
        t0 = self.clock()
        by_end = {id(d.source): d for d in self.directions}
        now = 0.0
        while not stop.is_set() and (duration_s is None or now < duration_s):
            owners = {s: end for end in (self.a, self.b) for s in end.sockets(now)}
            readable, _, _ = select.select(list(owners), [], [], self._wait_s(now))
            now = self.clock() - t0
            for sock in readable:
                end = owners[sock]
                stage = by_end[id(end)].stage
                for piece in end.read(sock):
                    stage.push(piece, now)
            for d in self.directions:
                for _, piece in d.stage.pop_due(now):
                    if not d.sink.send(piece):
                        d.unsent += 1
            now = self.clock() - t0
        return now

    def _wait_s(self, now: float) -> float:
        due = [t for t in (d.stage.next_due_s() for d in self.directions) if t is not None]
        return max(0.0, min([_MAX_WAIT_S, *(t - now for t in due)]))
