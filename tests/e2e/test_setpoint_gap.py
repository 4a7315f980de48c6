"""The setpoint stream never stalls, not even at the switch to OFFBOARD, whose heartbeat comes
up to a second after the ACK on PX4 (1 Hz, docs/mavlink.md, 'Waiting for the estimator').

The persona's heartbeat is in step with the arming (its ACK waits for it), the climb takes the
same time in every flight, so a 1.7 s pre-stream asks for OFFBOARD about half a second before
the heartbeat that shows it: the wait the issue saw on PX4 SIH (0.48-0.64 s). The companion's
loop must keep its pace meanwhile, and the stream's longest gap is reported.
"""

from __future__ import annotations

import re

import pytest

from tests.support.flights import Processes, assert_landed_on_marker

MAX_GAP_S = 0.25  # a quarter of PX4's COM_OF_LOSS_T (1 s)


@pytest.mark.realtime
@pytest.mark.parametrize("driver", ["pymavlink", "mavsdk"])
def test_the_longest_setpoint_gap_stays_short_through_the_offboard_switch(
        procs: Processes, driver: str) -> None:
    sim = procs.start_sim(procs.track(), "px4")
    run = procs.run_companion("--driver", driver, "--connect", sim.connect, "--max-time", "60",
                              "--set", "runtime.offboard_prestream_s=1.7")
    assert_landed_on_marker(run, sim)
    log = run.log()
    gap = run.summary["stream"]["setpoint_gap_max_s"]
    assert gap < MAX_GAP_S, f"the setpoint stream stalled for {gap:.3f} s:\n{log}"
    assert re.search(r"setpoint stream: \d+ sent, longest gap between two \d+ ms", log)
    streaming = log[log.index("streaming setpoints at"):log.index("phase OFFBOARD -> LANDING")]
    stalls = [float(s) for s in re.findall(r"companion loop stalled for ([\d.]+) s", streaming)]
    assert max(stalls, default=0.0) < MAX_GAP_S, f"the loop stalled while streaming:\n{log}"
