"""The autopilot's human messages (refusals, failsafes, state changes): kept for STATUSTEXT and
logged as they are said."""

from __future__ import annotations

import logging

from simbridge.autopilot.modes import Severity
from simbridge.autopilot.telemetry import AutopilotEvent

log = logging.getLogger(__name__)

_LOG_LEVEL = {
    Severity.EMERGENCY: logging.CRITICAL,
    Severity.ALERT: logging.CRITICAL,
    Severity.CRITICAL: logging.CRITICAL,
    Severity.ERROR: logging.ERROR,
    Severity.WARNING: logging.WARNING,
    Severity.NOTICE: logging.INFO,
    Severity.INFO: logging.INFO,
    Severity.DEBUG: logging.DEBUG,
}


class EventLog:
    """Pending :class:`~simbridge.autopilot.telemetry.AutopilotEvent` messages, oldest first."""

    def __init__(self) -> None:
        self._events: list[AutopilotEvent] = []

    def say(self, t_s: float, severity: Severity, text: str) -> None:
        self._events.append(AutopilotEvent(t_s, severity, text))
        log.log(_LOG_LEVEL[severity], "t=%.3f %s", t_s, text)

    @property
    def pending(self) -> tuple[AutopilotEvent, ...]:
        return tuple(self._events)

    def pop(self) -> list[AutopilotEvent]:
        """The pending messages; empties the log."""
        out, self._events = self._events, []
        return out
