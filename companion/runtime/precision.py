"""``companion run --precision-landing``: the autopilot's own precision landing takes the descent
(docs/mavlink.md, "Precision landing"; README, "Precision landing by the autopilot").

From the first frame with the marker in view, each new frame's marker floor position (the
tracker's floor geometry, :attr:`~companion.core.pilot.CorePilot.marker_ne`) goes to the vehicle
as LANDING_TARGET. When the core decides to land on the marker (centred over it, or not centred
in time but in view), :class:`PrecisionLanding` asks the autopilot to land in precision instead
of landing in place; the flight loop then only watches. The companion keeps its safety: a
refused hand-over leaves the companion's own landing (it says so), and a vehicle that drifts
farther than ``precision_drift_m`` from the marker is stopped in the autopilot's hold mode.
"""

from __future__ import annotations

import logging
import math

from companion.adapters.vehicle_link import CommandRefused, LinkError, VehicleLink
from companion.core.pilot import CorePilot
from companion.core.types import Decision, MissionState, Telemetry
from companion.runtime.background import BackgroundCommand
from companion.runtime.params import RuntimeParams

log = logging.getLogger(__name__)

HANDED_OVER = "landed on the marker (the autopilot's precision landing)"


class PrecisionLanding:
    """The hand-over to the autopilot's precision landing (see the module docstring)."""

    def __init__(self, link: VehicleLink, pilot: CorePilot, runtime: RuntimeParams,
                 algorithm: str) -> None:
        self.link, self.pilot = link, pilot
        self.drift_m = runtime.precision_drift_m
        self.wanted = runtime.precision_landing
        self.active = False  # the autopilot flies the descent
        self.asked = False  # the hand-over is asked once
        self._request: BackgroundCommand | None = None  # the hand-over, while it waits
        self.marker_ne: tuple[float, float] | None = None  # the newest one sent
        self.sent = 0
        if self.wanted and algorithm != "redline":
            log.warning("--precision-landing needs the marker's floor position, which only the "
                        "redline tracker measures (preset %s): the companion lands itself",
                        algorithm)
            self.wanted = False

    def on_frame(self, telemetry: Telemetry) -> None:
        """A new frame was processed: send the marker in it, if any, as LANDING_TARGET."""
        marker = self.pilot.marker_ne if self.wanted else None
        if marker is None:
            return
        self.marker_ne = marker
        try:
            self.link.send_landing_target(marker, telemetry)
        except LinkError as exc:  # a driver that cannot send it: no hand-over either
            log.error("%s: the companion lands itself", exc)
            self.wanted = False
            return
        if self.sent == 0:
            log.info("marker found: sending LANDING_TARGET at the camera's rate")
        self.sent += 1

    @property
    def asking(self) -> bool:
        """The hand-over is asked and the autopilot has not shown its mode yet."""
        return self._request is not None

    def hand_over(self, decision: Decision) -> bool | None:
        """At the core's landing on the marker: ask for the precision landing, on a thread of
        its own (PX4 shows the mode in its next 1 Hz heartbeat; meanwhile the loop goes on and
        the targets with it). True: the autopilot has it; False: the companion lands itself
        (refused: said why); None: asked, not answered yet."""
        if self._request is None:
            if self.asked or not (self.wanted and decision.state is MissionState.LANDING
                                  and self.sent):
                return False
            self.asked = True
            self._request = BackgroundCommand("precision landing", self.link.precision_land)
            return None
        if not self._request.done():
            return None
        request, self._request = self._request, None
        try:
            request.result()
        except CommandRefused as exc:
            log.error("precision landing refused (%s): the companion lands itself", exc)
            self.wanted = False  # no more LANDING_TARGET
            return False
        self.active = True
        log.info("descent handed to the autopilot's precision landing (mode %s) after %d "
                 "landing targets", self.link.flight_mode, self.sent)
        return True

    def drifted(self, telemetry: Telemetry) -> str | None:
        """While the autopilot lands: why the companion must stop it, or None."""
        if not self.active or self.marker_ne is None or telemetry.landed:
            return None
        north, east, _ = telemetry.position_ned_m
        off = math.hypot(north - self.marker_ne[0], east - self.marker_ne[1])
        if off <= self.drift_m:
            return None
        self.active = False
        return (f"the vehicle drifted {off:.2f} m from the marker (over {self.drift_m:g} m) "
                "during the autopilot's precision landing")
