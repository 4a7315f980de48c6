"""Property tests of the flight log's records: telemetry, decisions and IPS results come back
exactly, as JSON and through a real MCAP file (writer, then reader)."""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from numpy.typing import NDArray

from companion.core.ips import IpsResult
from companion.core.params import preset
from companion.core.types import Decision, MissionState, Telemetry
from companion.flightlog import FlightRecorder, RecordingPilot, flight_info, read_flight_log
from companion.flightlog import schema as s
from tests.support.strategies import decisions, ips_results, properties, telemetry

ANY_FLOAT = st.floats(allow_nan=True, allow_infinity=True)


@properties(300)
@given(telemetry())
def test_telemetry_survives_json_text(tel: Telemetry) -> None:
    assert s.telemetry_from_json(json.loads(s.dumps(s.telemetry_to_json(tel)))) == tel


@properties(300)
@given(decisions())
def test_a_decision_survives_json_text(decision: Decision) -> None:
    assert s.decision_from_json(json.loads(s.dumps(s.decision_to_json(decision)))) == decision


@properties(300)
@given(st.integers(0, 2**40), ANY_FLOAT, telemetry(), decisions(), st.data())
def test_the_fast_step_text_is_the_step_record_as_json(call: int, t_s: float, tel: Telemetry,
                                                       decision: Decision, data: st.DataObject
                                                       ) -> None:
    """step_json_text formats by hand: it must say what json.dumps of step_to_json says, for any
    float (NaN and infinities too) and any reason text."""
    if data.draw(st.booleans()):  # a telemetry value JSON has no number for
        tel = Telemetry(tel.position_ned_m, tel.velocity_ned_m_s, data.draw(ANY_FLOAT),
                        tel.landed, tel.roll_rad, tel.pitch_rad)
    text = s.step_json_text(call, t_s, tel, decision)
    assert s.dumps(json.loads(text)) == s.dumps(s.step_to_json(call, t_s, tel, decision))


@properties(200)
@given(ips_results())
def test_the_recorded_ips_result_survives_json_text(result: IpsResult) -> None:
    recorded = s.ips_to_json(result)
    assert json.loads(s.dumps(recorded)) == recorded  # what replay compares, bit for bit
    assert recorded["mask_nonzero"] == np.count_nonzero(result.mask)


class _Scripted:
    """A core that answers with the given IPS results and decisions, in turn."""

    def __init__(self, results: list[IpsResult], decisions: list[Decision]) -> None:
        self._results, self._decisions = iter(results), iter(decisions)
        self.state = MissionState.TAKEOFF

    def on_frame(self, t_s: float, frame_rgb: NDArray[np.uint8]) -> IpsResult:
        return next(self._results)

    def step(self, t_s: float, telemetry: Telemetry) -> Decision:
        return next(self._decisions)


FRAMES = hnp.arrays(np.uint8, st.tuples(st.integers(1, 6), st.integers(1, 8), st.just(3)))
CALLS = st.lists(st.one_of(st.tuples(st.just("frame"), FRAMES, ips_results()),
                           st.tuples(st.just("step"), telemetry(), decisions())),
                 min_size=1, max_size=12)


@properties(40)
@given(CALLS)
def test_a_recorded_flight_reads_back_call_for_call(calls: list[tuple[str, object, object]]
                                                   ) -> None:
    """Frames, IPS results, telemetry and decisions through the MCAP writer and reader."""
    results = [c[2] for c in calls if c[0] == "frame"]
    steps = [c[2] for c in calls if c[0] == "step"]
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "f.mcap"
        rec = FlightRecorder(path, background=False)
        rec.metadata(s.META_FLIGHT, flight_info("test", "simulated", "none: test"))
        pilot = RecordingPilot(_Scripted(results, steps), rec,  # type: ignore[arg-type]
                               preset("paper"), 8, 6)
        for k, (kind, a, _) in enumerate(calls):
            if kind == "frame":
                pilot.on_frame(0.01 * k, a)  # type: ignore[arg-type]
            else:
                pilot.step(0.01 * k, a)  # type: ignore[arg-type]
        rec.close()
        log = read_flight_log(path)
    assert len(log.calls) == len(calls)
    frames, ips, recorded_steps = iter(log.frames), iter(results), iter(log.steps)
    for k, (kind, a, b) in enumerate(calls):
        if kind == "frame":
            frame = next(frames)
            assert frame.call == k and np.array_equal(frame.rgb(), a)  # type: ignore[arg-type]
            assert log.ips[k] == s.normalised(s.ips_to_json(next(ips)))
        else:
            step = next(recorded_steps)
            assert (step.call, step.telemetry, step.decision) == (k, a, b)
