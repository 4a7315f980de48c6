"""Commands with parameters no handler can use: answered FAILED, counted, no traceback."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import all as mav

from tests.support.persona_sim import Sim


@pytest.mark.parametrize("persona", ["px4", "ardupilot"])
@pytest.mark.parametrize("bad", [math.nan, math.inf, -1e30])
def test_commands_with_unusable_parameters_fail_without_a_traceback(
        persona: str, bad: float, caplog: pytest.LogCaptureFixture) -> None:
    sim = Sim(persona)
    commands = (mav.MAV_CMD_DO_SET_MODE, mav.MAV_CMD_SET_MESSAGE_INTERVAL,
                mav.MAV_CMD_GET_MESSAGE_INTERVAL, mav.MAV_CMD_REQUEST_MESSAGE)
    results = [sim.command(cmd, *[bad] * 7) for cmd in commands]  # each answered, once
    if not math.isfinite(bad):  # no integer to read from them
        assert results == [mav.MAV_RESULT_FAILED] * len(commands)
        assert sim.persona.bad_commands == len(commands)
    assert not [r for r in caplog.records if r.exc_info], "a traceback was logged"
    assert sim.command(mav.MAV_CMD_DO_SET_MODE, 1, 4 if persona == "ardupilot" else 6) in (
        mav.MAV_RESULT_ACCEPTED, mav.MAV_RESULT_TEMPORARILY_REJECTED)  # still serving
