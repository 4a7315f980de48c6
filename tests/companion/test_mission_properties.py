"""Property tests of the mission: the state machine and the pilot driven by generated sequences
of vision flags, frames, telemetry and time."""

from __future__ import annotations

import math

import cv2
import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from companion.core.mission import MissionStateMachine, VisionFlags
from companion.core.params import MissionParams, PlannerParams, preset
from companion.core.pilot import Pilot
from companion.core.types import MissionState, Telemetry
from tests.support.strategies import finite, properties, telemetry

LANDING_STATES = (MissionState.LANDING, MissionState.SAFE_LANDING, MissionState.LANDED)
HEIGHTS = st.one_of(st.just(1.1), finite(0.0, 1.5))
ERRORS = st.one_of(st.tuples(finite(-1.7, 1.7), finite(-1.7, 1.7)),  # centred
                   st.tuples(finite(-40.0, 40.0), finite(-40.0, 40.0)))
FLAGS = st.builds(VisionFlags, st.booleans(), st.booleans(), ERRORS)
# (seconds since the previous update, height, landed, the flags of a frame that just came in)
UPDATES = st.lists(st.tuples(st.floats(0.005, 0.6), HEIGHTS, st.sampled_from([False] * 4 + [True]),
                             st.none() | FLAGS), min_size=1, max_size=80)
MISSIONS = st.builds(lambda hold, recovered, frames: MissionParams(
    lost_hold_s=hold, recovered_s=recovered, frame_timeout_s=frames),
    finite(0.0, 4.0), finite(0.0, 2.0), st.floats(0.05, 2.0))


def fly_machine(params: MissionParams, land_speed: float | None,
                updates: list[tuple[float, float, bool, VisionFlags | None]]
                ) -> list[tuple[float, MissionState]]:
    machine = MissionStateMachine(params, PlannerParams(), land_speed)
    t, last_frame_s, out = 0.0, None, []
    for dt, height, landed, flags in updates:
        t += dt
        if flags is not None:
            last_frame_s = t
        tel = Telemetry((0.0, 0.0, -height), (0.0, 0.0, 0.0), 0.0, landed)
        out.append((t, machine.update(t, tel, flags, last_frame_s)))
    return out


@properties(300)
@given(MISSIONS, st.none() | st.just(0.05), UPDATES)
def test_the_machine_never_leaves_landed(params: MissionParams, land_speed: float | None,
                                         updates: list[tuple[float, float, bool,
                                                             VisionFlags | None]]) -> None:
    states = [state for _, state in fly_machine(params, land_speed, updates)]
    if MissionState.LANDED in states:
        assert set(states[states.index(MissionState.LANDED):]) == {MissionState.LANDED}


@properties(300)
@given(MISSIONS, st.none() | st.just(0.05), UPDATES)
def test_holding_ends_within_lost_hold_s_of_the_first_loss(
        params: MissionParams, land_speed: float | None,
        updates: list[tuple[float, float, bool, VisionFlags | None]]) -> None:
    """The hold counts from the first loss until the mission has gone ``recovered_s`` in one
    state without a loss: holding, finding the line and losing it again does not restart it."""
    first_loss_s: float | None = None
    changed_s, previous = 0.0, MissionState.TAKEOFF
    for t, state in fly_machine(params, land_speed, updates):
        if state is not previous:
            changed_s, previous = t, state
        if state is MissionState.HOLDING:
            first_loss_s = t if first_loss_s is None else first_loss_s
            assert t - first_loss_s < params.lost_hold_s, "held past lost_hold_s"
        elif first_loss_s is not None and t - changed_s >= params.recovered_s:
            first_loss_s = None


def _frames() -> list[np.ndarray]:
    """Grey floor, lines at four bearings, a line ending in the marker, markers, noise."""
    grey = np.full((120, 160, 3), 128, np.uint8)
    frames = [grey]
    for end in ((80, 0), (159, 60), (80, 119), (0, 0)):
        frames.append(cv2.line(grey.copy(), (80, 60), end, (255, 0, 0), 15))
    ending = cv2.line(grey.copy(), (80, 119), (80, 40), (255, 0, 0), 15)
    frames.append(cv2.circle(ending, (80, 30), 15, (255, 0, 0), -1))
    for centre in ((80, 60), (81, 59), (110, 40)):
        frames.append(cv2.circle(grey.copy(), centre, 15, (255, 0, 0), -1))
    frames.append(np.random.default_rng(0).integers(0, 256, (120, 160, 3), dtype=np.uint8))
    return frames


FRAMES = _frames()
STEPS = st.lists(st.tuples(st.floats(0.005, 0.4), telemetry(height_m=(0.0, 1.5)),
                           st.none() | st.sampled_from(range(len(FRAMES)))),
                 min_size=1, max_size=60)


@properties(60)
@given(st.sampled_from(["paper", "redline", "authors"]), STEPS)
def test_every_decision_is_finite_lands_when_it_says_and_stays_landed(
        name: str, steps: list[tuple[float, Telemetry, int | None]]) -> None:
    pilot = Pilot(preset(name), 160, 120)
    t, landed = 0.0, False
    for dt, tel, frame in steps:
        t += dt
        if frame is not None:
            pilot.on_frame(t, FRAMES[frame])
        decision = pilot.step(t, tel)
        sp = decision.setpoint
        assert all(math.isfinite(v) for v in (sp.north_m, sp.east_m, sp.down_m, sp.yaw_rad))
        assert decision.land is (decision.state in LANDING_STATES)
        assert not landed or decision.state is MissionState.LANDED
        landed = decision.state is MissionState.LANDED
