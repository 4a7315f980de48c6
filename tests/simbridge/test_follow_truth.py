"""The simulator's ground truth as the bridge reads it (simbridge/follow/truth.py): frames and
units of HIL_STATE_QUATERNION and SIM_STATE, and the personas' own truth messages."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import all as M  # noqa: N812 (pymavlink's module is 'all')

from simbridge.autopilot.modes import FlightMode, LandedState
from simbridge.autopilot.telemetry import VehicleTelemetry
from simbridge.follow.truth import Reference, TruthParams, truth_samples
from simbridge.mavlink import messages
from simbridge.mavlink.geo import Home

HOME = Home(47.397742, 8.545594, 488.0)
REF = Reference(HOME, (0.5, -0.2, 0.1))  # home is not at the local origin: its x, y, z count


def _pack(msg: M.MAVLink_message) -> M.MAVLink_message:
    """Through the wire and back (real packing: degE7 ints, floats)."""
    mav = M.MAVLink(None, srcSystem=1, srcComponent=1)
    return mav.decode(bytearray(msg.pack(mav)))


def test_global_and_local_are_inverse_around_home() -> None:
    for ned in ((0.0, 0.0, 0.0), (3.2, -7.5, -1.1), (-40.0, 25.0, 2.0)):
        back = HOME.to_local(*HOME.to_global(*ned))
        assert back == pytest.approx(ned, abs=1e-9)


def test_hil_state_quaternion_is_in_dege7_mm_and_cm_per_s_in_the_homes_frame() -> None:
    lat, lon, alt = HOME.to_global(1.0, 2.0, -1.5)  # 1.5 m above home
    q = (math.cos(0.25), 0.0, 0.0, math.sin(0.25))  # yawed 0.5 rad
    msg = _pack(M.MAVLink_hil_state_quaternion_message(
        12_345_678, q, 0, 0, 0, round(lat * 1e7), round(lon * 1e7), round(alt * 1e3),
        50, -25, 10, 0, 0, 0, 0, 0))
    samples = truth_samples(msg, REF, 99.0)
    assert samples is not None
    position, attitude = samples
    assert position.t_s == pytest.approx(12.345678) and attitude.t_s == position.t_s
    assert position.position_ned_m == pytest.approx((1.5, 1.8, -1.4), abs=0.012)  # degE7
    assert position.velocity_ned_m_s == pytest.approx((0.5, -0.25, 0.1))
    assert attitude.quaternion == pytest.approx(q, abs=1e-6)


@pytest.mark.parametrize("with_int", [True, False])
def test_sim_state_prefers_its_dege7_fields_and_falls_back_to_float_degrees(
        with_int: bool) -> None:
    lat, lon, alt = HOME.to_global(-3.0, 4.0, 0.2)
    ints = (round(lat * 1e7), round(lon * 1e7)) if with_int else (0, 0)
    msg = _pack(M.MAVLink_sim_state_message(1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, lat, lon,
                                            alt, 0, 0, 0.3, 0.0, -0.1, *ints))
    samples = truth_samples(msg, REF, 42.0)
    assert samples is not None
    position, _ = samples
    assert position.t_s == 42.0  # no time stamp: its arrival
    # float32 degrees are good to about a metre here; degE7 to about a centimetre
    assert position.position_ned_m == pytest.approx((-2.5, 3.8, 0.3),
                                                    abs=0.012 if with_int else 1.5)
    assert position.velocity_ned_m_s == pytest.approx((0.3, 0.0, -0.1))


def test_a_truth_that_is_not_finite_or_another_message_gives_nothing() -> None:
    bad = M.MAVLink_sim_state_message(math.nan, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 47.4, 8.5,
                                      488, 0, 0, 0, 0, 0, 0, 0)
    assert truth_samples(bad, REF, 0.0) is None
    assert truth_samples(M.MAVLink_attitude_message(0, 0, 0, 0, 0, 0, 0), REF, 0.0) is None


def _telemetry(ned: tuple[float, float, float]) -> VehicleTelemetry:
    q = (math.cos(0.1), 0.0, 0.0, math.sin(0.1))
    return VehicleTelemetry(3.5, ned, (0.2, -0.1, 0.0), 0.0, 0.0, 0.2, q, (0.0, 0.0, 0.0),
                            (0.0,) * 4, LandedState.IN_AIR, True, FlightMode.OFFBOARD, None,
                            None, 0.0)


@pytest.mark.parametrize("build", [messages.hil_state_quaternion, messages.sim_state])
def test_the_personas_truth_reads_back_as_the_true_local_position(build: object) -> None:
    truth = _telemetry((0.6, 0.75, -1.1))
    msg = _pack(build(truth, HOME))  # type: ignore[operator]
    samples = truth_samples(msg, Reference(HOME, (0.0, 0.0, 0.0)), 3.5)
    assert samples is not None
    assert samples[0].position_ned_m == pytest.approx(truth.position_ned_m, abs=0.012)
    assert samples[1].quaternion == pytest.approx(truth.quaternion, abs=1e-6)


def test_truth_params_refuse_nonsense() -> None:
    with pytest.raises(ValueError):
        TruthParams(wait_s=-1.0)
