"""Property test of the simulator's MAVLink receive path on hostile packets: well-formed MAVLink
2 packets of any message id with any payload (NaN, inf, 1e30, extremes; from the client's ids
and aimed at the vehicle; redline-fuzz's generator) into a flying PX4 persona, on simulated time,
never raise and never make the vehicle's position, attitude or target non-finite."""

from __future__ import annotations

import math
import random

from hypothesis import given
from hypothesis import strategies as st
from pymavlink.dialects.v20 import all as mav

from redline_tools.fuzz.packets import PacketMaker
from tests.support.persona_sim import CLIENT, Sim
from tests.support.strategies import properties


def _flying() -> Sim:
    sim = Sim()
    sim.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    sim.stream_setpoints(1.2, (0.0, 0.0, -1.0))
    assert sim.command(mav.MAV_CMD_DO_SET_MODE, 1, 6) == 0
    sim.stream_setpoints(0.5, (0.0, 0.0, -1.0))
    return sim


@properties(40)
@given(st.integers(0, 2**32 - 1), st.integers(1, 60))
def test_hostile_packets_never_raise_nor_make_the_vehicle_non_finite(seed: int, n: int) -> None:
    sim = _flying()
    maker = PacketMaker(random.Random(seed), mav, CLIENT, (1, 1))
    parser = mav.MAVLink(None)
    parser.robust_parsing = True
    for _ in range(n):
        sim.link.inbox.extend(parser.parse_buffer(maker.packet()[1]) or [])
        sim.run(0.01)
    tel = sim.ap.telemetry()
    values = [*tel.position_ned_m, *tel.velocity_ned_m_s, tel.yaw_rad,
              *(tel.target_position_ned_m or ())]
    assert all(math.isfinite(v) for v in values), values
