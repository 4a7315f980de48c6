"""Autopilot faults on purpose: what goes wrong, and when, on the autopilot's clock.

An :class:`AutopilotFault` is one ``--autopilot-fault KIND:START[:VALUE]``: KIND happens START
seconds after the vehicle first armed (docs/mavlink.md, "Autopilot faults on purpose"):

* ``mode``: a pilot switches the vehicle to VALUE (a mode name the persona knows);
* ``estimate-lost``: no local position estimate for VALUE seconds;
* ``estimate-jump``: the estimate jumps VALUE metres north and stays offset;
* ``low-battery``: the battery reads low from then on (the battery failsafe lands);
* ``reboot``: the autopilot is silent for VALUE seconds and comes back freshly booted.

:class:`FaultSchedule` is pure: :meth:`FaultSchedule.step` takes the time and whether the
vehicle is armed and returns the faults that start; what a fault does to the vehicle is the
persona's (:mod:`simbridge.mavlink.fault_injection`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

KINDS = ("mode", "estimate-lost", "estimate-jump", "low-battery", "reboot")
_VALUE = {  # what VALUE is, per kind; None: the kind takes none
    "mode": "a mode name", "estimate-lost": "seconds", "estimate-jump": "metres",
    "low-battery": None, "reboot": "seconds",
}


@dataclass(frozen=True)
class AutopilotFault:
    """One fault: ``kind`` (one of :data:`KINDS`), ``start_s`` after arming, its value."""

    kind: str
    start_s: float
    mode: str | None = None  # "mode": the mode a pilot switches to
    amount: float | None = None  # estimate-lost, reboot: seconds; estimate-jump: metres north

    def active(self, t_s: float, armed_s: float | None) -> bool:
        """Started by ``t_s`` (the vehicle first armed at ``armed_s``) and, for a fault that
        lasts (estimate-lost, reboot), not over yet; low-battery lasts for good."""
        if armed_s is None or t_s < armed_s + self.start_s:
            return False
        if self.kind in ("estimate-lost", "reboot"):
            assert self.amount is not None
            return t_s < armed_s + self.start_s + self.amount
        return True


def parse_autopilot_fault(text: str) -> AutopilotFault:
    """``KIND:START[:VALUE]`` as an :class:`AutopilotFault`; ValueError saying what is wrong."""
    parts = text.split(":")
    kind = parts[0]
    if kind not in KINDS:
        raise ValueError(f"unknown autopilot fault {kind!r} (one of {', '.join(KINDS)})")
    wants = _VALUE[kind]
    if len(parts) != (3 if wants else 2):
        shape = f"{kind}:START:VALUE ({wants})" if wants else f"{kind}:START"
        raise ValueError(f"{text!r}: write {shape}")
    start = _number(parts[1], "START")
    if start < 0:
        raise ValueError(f"{text!r}: START must be >= 0 s after arming")
    if kind == "mode":
        if not parts[2]:
            raise ValueError(f"{text!r}: name the mode a pilot switches to")
        return AutopilotFault(kind, start, mode=parts[2].lower())
    if wants is None:
        return AutopilotFault(kind, start)
    amount = _number(parts[2], "VALUE")
    if kind != "estimate-jump" and amount <= 0:
        raise ValueError(f"{text!r}: VALUE must be > 0 {wants}")
    return AutopilotFault(kind, start, amount=amount)


def _number(text: str, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"{what} {text!r} is not a number") from None
    if not math.isfinite(value):
        raise ValueError(f"{what} {text!r} must be finite")
    return value


class FaultSchedule:
    """When each fault starts, counted from the vehicle's first arming (see the module
    docstring); a fault starts once."""

    def __init__(self, faults: Sequence[AutopilotFault]) -> None:
        self.faults = tuple(faults)
        self.armed_s: float | None = None  # when the vehicle first armed
        self._pending = sorted(self.faults, key=lambda f: f.start_s)

    def step(self, t_s: float, armed: bool) -> list[AutopilotFault]:
        """The faults that start at ``t_s``, in order."""
        if self.armed_s is None:
            if not armed:
                return []
            self.armed_s = t_s
        due = [f for f in self._pending if t_s >= self.armed_s + f.start_s]
        if due:
            self._pending = self._pending[len(due):]
        return due

    def active(self, kind: str, t_s: float) -> bool:
        """Whether a fault of ``kind`` is in effect at ``t_s``."""
        return any(f.kind == kind and f.active(t_s, self.armed_s) for f in self.faults)
