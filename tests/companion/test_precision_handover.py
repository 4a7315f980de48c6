"""``--precision-landing`` in the real-time mission (companion/runtime/precision.py), over the
in-memory vehicle (tests/support/mission_fakes.py) on a stepped clock: the marker goes out as
landing targets, the descent is handed to the autopilot, and the companion keeps its safety."""

from __future__ import annotations

from dataclasses import dataclass, field

from companion.adapters.camera import Frame
from companion.adapters.vehicle_link import CommandRefused, VehicleLink
from companion.core.params import PRESETS
from companion.core.types import Telemetry
from companion.runtime.context import FrameSourceLike
from companion.runtime.mission import Mission
from companion.runtime.outcome import ExitCode, Outcome
from companion.runtime.params import RuntimeParams
from tests.support.clock import SteppedClock
from tests.support.mission_fakes import FakeCamera, FakeVehicleLink, ScriptedPilot


@dataclass
class PrecisionLink(FakeVehicleLink):
    """The fake vehicle, with a precision landing (refused when ``refuse_precision``)."""

    refuse_precision: bool = False
    targets: list[tuple[float, tuple[float, float]]] = field(default_factory=list)

    def precision_land(self) -> None:
        self._call("precision_land")
        if self.refuse_precision:
            raise CommandRefused("DO_SET_MODE AUTO.PRECLAND", "TEMPORARILY_REJECTED")
        self.mode = "LAND"

    def send_landing_target(self, marker_ne: tuple[float, float], telemetry: Telemetry) -> None:
        self.targets.append((self.clock.now(), marker_ne))


def _fly(link: PrecisionLink, pilot: ScriptedPilot, preset: str = "redline") -> Outcome:
    clock = link.clock
    assert isinstance(clock, SteppedClock)

    def camera(_: VehicleLink) -> tuple[FrameSourceLike, Frame]:
        source = FakeCamera(link.clock)
        frame = source.latest()
        assert frame is not None
        return source, frame

    runtime = RuntimeParams(max_time_s=60.0, precision_landing=True)
    mission = Mission(link, camera, PRESETS[preset], runtime, clock, lambda p, w, h: pilot)
    with clock:
        return mission.run()


def _marker_pilot(ne: tuple[float, float] = (0.1, 0.0)) -> ScriptedPilot:
    pilot = ScriptedPilot()
    pilot.marker_ne = ne
    return pilot


def test_the_descent_is_handed_to_the_autopilot_with_landing_targets_before_and_after() -> None:
    link = PrecisionLink(SteppedClock())
    out = _fly(link, _marker_pilot())
    assert out.code is ExitCode.OK, out.summary_line()
    assert "(the autopilot's precision landing)" in out.summary_line()
    names = link.names()
    assert "precision_land" in names and "land" not in names  # never the ordinary landing
    handed = next(t for t, n in link.calls if n == "precision_land")
    assert any(t < handed for t, _ in link.targets) and any(t > handed for t, _ in link.targets)
    assert all(t <= handed + 0.05 for t, _ in link.setpoints)  # the setpoints stopped
    assert {ne for _, ne in link.targets} == {(0.1, 0.0)}


def test_a_refused_precision_landing_lands_by_the_companion() -> None:
    link = PrecisionLink(SteppedClock(), refuse_precision=True)
    out = _fly(link, _marker_pilot())
    assert out.code is ExitCode.OK, out.summary_line()
    names = link.names()
    assert names.index("precision_land") < names.index("land")
    assert "precision landing" not in out.summary_line()


def test_a_drift_off_the_marker_during_the_autopilots_landing_is_stopped() -> None:
    link = PrecisionLink(SteppedClock())
    pilot = _marker_pilot()
    link.after("precision_land", 0.3, lambda: setattr(pilot, "marker_ne", (0.6, 0.0)))
    out = _fly(link, pilot)
    assert out.code is ExitCode.SAFETY, out.summary_line()
    assert "drifted 0.60 m from the marker" in out.message
    assert link.names().index("precision_land") < link.names().index("hold")


def test_without_the_redline_tracker_the_companion_lands_itself() -> None:
    link = PrecisionLink(SteppedClock())
    out = _fly(link, _marker_pilot(), preset="paper")
    assert out.code is ExitCode.OK, out.summary_line()
    assert "precision_land" not in link.names() and not link.targets
