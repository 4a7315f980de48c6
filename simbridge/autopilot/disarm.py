"""Auto-disarm: motors armed but idle on the floor for the rules' delay (a shorter one before the
first flight of an arming, as PX4's COM_DISARM_PRFLT and COM_DISARM_LAND)."""

from __future__ import annotations

from simbridge.autopilot.rules import AutopilotRules


class AutoDisarm:
    """The idle timer; the autopilot tells it when it arms, flies and lands."""

    def __init__(self, rules: AutopilotRules) -> None:
        self.rules = rules
        self.flew_since_arm = False
        self._idle_since: float | None = None

    def armed(self, t_s: float) -> None:
        self.flew_since_arm = False
        self._idle_since = t_s

    def landed(self, t_s: float) -> None:
        self._idle_since = t_s

    def stop(self) -> None:
        """Disarmed, or not idle on the floor: the timer stops."""
        self._idle_since = None

    def due(self, t_s: float) -> str | None:
        """While idle on the floor: the disarm message once the delay has passed, else None."""
        if self._idle_since is None:
            self._idle_since = t_s
        r = self.rules
        delay = r.disarm_after_land_s if self.flew_since_arm else r.disarm_preflight_s
        if delay is not None and t_s - self._idle_since >= delay:
            what = "after landing" if self.flew_since_arm else "before take-off"
            return f"Auto-disarmed: {delay:g} s on the ground {what}"
        return None
