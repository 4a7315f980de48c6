"""Property tests of the companion core on hostile telemetry: any sequence of samples, finite,
extreme or not finite (NaN, infinities, 1e30), mixed with good ones, never gives a setpoint
that is not finite or lies outside the fence (docs/design.md, the safety envelope)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from companion.core.params import preset
from companion.core.pilot import Pilot
from companion.core.types import Telemetry
from tests.support.strategies import finite, properties, telemetry

HOSTILE = st.one_of(st.floats(), st.sampled_from([math.nan, math.inf, -math.inf, 1e30, -1e30]),
                    finite(-3.0, 3.0))
BAD = st.builds(Telemetry, st.tuples(HOSTILE, HOSTILE, HOSTILE), st.tuples(HOSTILE, HOSTILE,
                                                                            HOSTILE),
                HOSTILE, st.booleans(), HOSTILE, HOSTILE)
SAMPLES = st.lists(st.tuples(st.floats(0.005, 0.4), st.one_of(telemetry(height_m=(0.0, 1.5)),
                                                              BAD), st.booleans()),
                   min_size=1, max_size=60)
LINE = np.full((120, 160, 3), 128, np.uint8)
LINE[:, 70:90] = (255, 0, 0)  # a red line straight ahead: the pilot follows it


@properties(150)
@given(st.sampled_from(["paper", "redline"]), SAMPLES)
def test_every_setpoint_is_finite_and_inside_the_fence(
        name: str, samples: list[tuple[float, Telemetry, bool]]) -> None:
    pilot = Pilot(preset(name), 160, 120)
    t = 0.0
    for dt, tel, frame in samples:
        t += dt
        if frame:
            pilot.on_frame(t, LINE)
        sp = pilot.step(t, tel).setpoint
        assert sp.is_finite(), sp
        if pilot.envelope.origin_ned_m is not None:
            assert pilot.envelope.contains(sp), sp
        hold = pilot.hold_setpoint()
        assert hold is None or pilot.envelope.contains(hold)
