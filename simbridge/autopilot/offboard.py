"""The offboard setpoint stream's proof of life: PX4 enters OFFBOARD only while setpoints stream
fast enough, and its loss failsafe fires when they stop (the rules say how fast, how long)."""

from __future__ import annotations

import math
from collections import deque

from simbridge.autopilot.rules import AutopilotRules


class SetpointStream:
    """When position setpoints arrived (any mode counts) and what that allows."""

    def __init__(self, rules: AutopilotRules) -> None:
        self.rules = rules
        self.last_t_s: float | None = None
        self._times: deque[float] = deque()

    def record(self, t_s: float) -> None:
        self._times.append(t_s)
        self.last_t_s = t_s
        self._prune(t_s)

    def _prune(self, t_s: float) -> None:
        horizon = t_s - self.rules.offboard_stream_window_s
        times = self._times
        while times and times[0] <= horizon:
            times.popleft()

    def streaming(self, t_s: float) -> bool:
        """Fast enough for OFFBOARD: more than rate x window setpoints in the window, the last
        within one period."""
        self._prune(t_s)
        r = self.rules
        if self.last_t_s is None or t_s - self.last_t_s > 1.0 / r.offboard_stream_rate_hz:
            return False
        return len(self._times) > r.offboard_stream_rate_hz * r.offboard_stream_window_s

    def refusal(self, t_s: float) -> str | None:
        """Why OFFBOARD is refused now, if it is (no stream, when the rules need one)."""
        r = self.rules
        if not r.offboard_requires_stream or self.streaming(t_s):
            return None
        return (f"Offboard refused: stream position setpoints at > {r.offboard_stream_rate_hz:g} "
                f"Hz for {r.offboard_stream_window_s:g} s before switching "
                f"(got {len(self._times)} in the last {r.offboard_stream_window_s:g} s)")

    def lost(self, t_s: float) -> bool:
        """Silent for longer than the loss timeout (never, without one)."""
        timeout = self.rules.offboard_loss_timeout_s
        return timeout is not None and (self.last_t_s is None or t_s - self.last_t_s > timeout)

    def loss_text(self, t_s: float) -> str:
        """The failsafe's message."""
        r = self.rules
        age = math.inf if self.last_t_s is None else t_s - self.last_t_s
        return (
            f"Failsafe: no offboard setpoint for {age:.1f} s (timeout "
            f"{r.offboard_loss_timeout_s:g} s), switching to {r.offboard_loss_action.value}"
        )
