"""simbridge's precision landing (simbridge/autopilot/precland*.py) as PX4 and ArduPilot fly it:
LANDING_TARGET steers the descent onto the target, and when targets stop each stack falls back
as docs/mavlink.md ("Precision landing") says. In process, on simulated time."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import all as mav

from companion.adapters.landing_target import landing_target
from companion.adapters.vehicle_link import AutopilotKind
from companion.core.tracking import rotation_body_to_ned
from companion.core.types import Telemetry
from simbridge.autopilot.modes import LandedState
from simbridge.harness.flights import fly_preset
from simbridge.lockstep.metrics import compute_metrics
from simbridge.lockstep.runner import LockstepParams
from simbridge.world.track import builtin_track
from tests.support.persona_sim import Sim

TARGET = (0.30, -0.20, 0.0)  # NED, m: 36 cm from where the vehicle hovers
PRECLAND = (4 << 16) | (9 << 24)  # AUTO.PRECLAND
LAND = 9  # ArduPilot Copter's custom mode


def _hovering(persona: str, *params: tuple[str, float]) -> Sim:
    """Flying offboard / guided at 1.1 m over the take-off point, at sim.t = 4 s."""
    sim = Sim(persona)
    for name, value in params:
        sim.persona.params.set_value(name, value)
    sim.fly_offboard()
    return sim


def _target_message(sim: Sim, persona: str) -> mav.MAVLink_message:
    """The target as the companion sends it (PX4: LOCAL_NED position; ArduPilot: BODY_FRD
    angles and distance), from the vehicle's own telemetry."""
    tel = sim.ap.telemetry()
    seen_from = Telemetry(tel.position_ned_m, tel.velocity_ned_m_s, tel.yaw_rad, False,
                          tel.roll_rad, tel.pitch_rad)
    kind = AutopilotKind.PX4 if persona == "px4" else AutopilotKind.ARDUPILOT
    t = landing_target(kind, TARGET[:2], seen_from, 0)
    return mav.MAVLink_landing_target_message(
        t.time_usec, 0, t.frame, t.angle_x_rad, t.angle_y_rad, t.distance_m, 0, 0, t.x_m,
        t.y_m, t.z_m, [1, 0, 0, 0], 2, t.position_valid)


def _land_with_targets(sim: Sim, persona: str, seconds: float, until: int | None = None) -> None:
    """Fly ``seconds`` sending targets at 5 Hz (the first ``until`` only, if given)."""
    every, sent, k = round(0.2 / sim.ap.dt_s), [0], [0]

    def target() -> None:
        if k[0] % every == 0 and (until is None or sent[0] < until):
            sim.link.inject(_target_message(sim, persona), (1, 191))
            sent[0] += 1
        k[0] += 1

    sim.run(seconds, target)


def _precision_land(sim: Sim, persona: str) -> None:
    _land_with_targets(sim, persona, 0.6)  # targets before the hand-over, as the companion does
    if persona == "px4":
        assert sim.command(mav.MAV_CMD_DO_SET_MODE, 1, 4, 9) == 0
    else:
        assert sim.command(mav.MAV_CMD_DO_SET_MODE, 1, LAND) == 0


def _landed_error_m(sim: Sim) -> float:
    assert sim.ap.landed_state is LandedState.ON_GROUND
    n, e, _ = sim.ap.ground_truth().position_ned_m
    return math.hypot(n - TARGET[0], e - TARGET[1])


@pytest.mark.parametrize("persona, params", [
    ("px4", ()), ("ardupilot", (("PLND_ENABLED", 1), ("PLND_TYPE", 1)))])
def test_the_precision_landing_lands_on_the_target(persona: str,
                                                   params: tuple[tuple[str, float], ...]) -> None:
    """PX4 approaches at its height first; ArduPilot steers while it descends, so from 36 cm
    away it lands short of the target (which is why the companion centres before the
    hand-over), closer than the 36 cm it started from."""
    sim = _hovering(persona, *params)
    _precision_land(sim, persona)
    _land_with_targets(sim, persona, 12.0)
    assert _landed_error_m(sim) < (0.02 if persona == "px4" else 0.1)
    if persona == "px4":
        assert sim.heartbeat().custom_mode == PRECLAND


def test_ardupilot_without_plnd_enabled_lands_where_it_is_and_ignores_the_targets() -> None:
    sim = _hovering("ardupilot")
    _precision_land(sim, "ardupilot")
    _land_with_targets(sim, "ardupilot", 8.0)
    assert _landed_error_m(sim) > 0.3


def test_px4_says_a_target_in_another_frame_is_unsupported_and_does_not_use_it() -> None:
    sim = _hovering("px4")
    sim.link.sent = []
    sim.send(mav.MAVLink_landing_target_message(0, 0, mav.MAV_FRAME_BODY_FRD, 0, 0, 0, 0, 0,
                                                *TARGET, [1, 0, 0, 0], 2, 1))
    sim.run(1.5)
    assert "landing target: coordinate frame 12 unsupported" in sim.texts()
    assert sim.persona.stack._precland.targets.count == 0  # type: ignore[attr-defined]


def test_px4_targets_that_stop_mid_descent_search_then_land_normally() -> None:
    """PLD_BTOUT after the last target PX4 holds, climbs to PLD_SRCH_ALT, and after
    PLD_SRCH_TOUT lands where it is (docs/mavlink.md, 'Precision landing: PX4')."""
    sim = _hovering("px4", ("PLD_BTOUT", 0.5), ("PLD_SRCH_ALT", 1.6), ("PLD_SRCH_TOUT", 2.0),
                    ("PLD_MAX_SRCH", 1))
    _precision_land(sim, "px4")
    heights: list[float] = []
    sim.link.sent = []
    _land_with_targets(sim, "px4", 4.5, until=21)  # 4.2 s more: into the descent, then none
    pl = sim.persona.stack._precland  # type: ignore[attr-defined]
    sim.run(12.0, lambda: heights.append(-sim.ap.ground_truth().position_ned_m[2]))
    texts = sim.texts()
    assert any(t.startswith("Lost landing target") for t in texts), texts
    assert "Climbing to search altitude." in texts and "Falling back to normal land." in texts
    assert max(heights) > 1.5  # it climbed to search
    assert pl.state_name() == "fallback" and sim.ap.landed_state is LandedState.ON_GROUND


def test_ardupilot_targets_that_stop_mid_descent_leave_an_ordinary_landing() -> None:
    """No rangefinder, PLND_ALT_MIN / MAX at their defaults: the target is 'out of range' once
    lost, and LAND goes on descending where it is."""
    sim = _hovering("ardupilot", ("PLND_ENABLED", 1), ("PLND_TYPE", 1))
    _precision_land(sim, "ardupilot")
    sim.link.sent = []
    _land_with_targets(sim, "ardupilot", 10.0, until=2)
    assert "PrecLand: Target Lost" in sim.texts()
    assert sim.ap.landed_state is LandedState.ON_GROUND


def test_ardupilot_strict_retries_when_its_limits_are_off() -> None:
    sim = _hovering("ardupilot", ("PLND_ENABLED", 1), ("PLND_TYPE", 1), ("PLND_ALT_MIN", 0),
                    ("PLND_ALT_MAX", 0), ("PLND_TIMEOUT", 1.0), ("PLND_RET_MAX", 1))
    _precision_land(sim, "ardupilot")
    sim.link.sent = []
    heights: list[float] = []
    _land_with_targets(sim, "ardupilot", 0.5, until=1)
    sim.run(20.0, lambda: heights.append(-sim.ap.ground_truth().position_ned_m[2]))
    texts = sim.texts()
    assert "PrecLand: Retrying" in texts and "PrecLand: Failsafe Measures" in texts, texts
    assert max(heights) > 2.0  # climbed 1.5 m above where it last saw the target
    assert sim.ap.landed_state is LandedState.ON_GROUND  # PLND_STRICT 1: held 7 s, then landed


def test_persona_parameters_reject_out_of_range_values() -> None:
    sim = Sim("px4")
    with pytest.raises(ValueError):
        sim.persona.params.set_value("PLD_BTOUT", -1)
    with pytest.raises(ValueError, match="fixed"):
        sim.persona.params.set_value("RTL_PLD_MD", 1)


def test_the_ardupilot_angles_point_from_a_tilted_vehicle_at_the_marker() -> None:
    """ArduPilot rebuilds the line of sight as (-tan(angle_y), tan(angle_x), 1) in body FRD
    (AC_PrecLand_MAVLink); at the given distance it must end on the marker."""
    tel = Telemetry((1.0, 2.0, -1.2), (0.0, 0.0, 0.0), 0.7, False, roll_rad=0.1,
                    pitch_rad=-0.15)
    t = landing_target(AutopilotKind.ARDUPILOT, (1.3, 1.8), tel, 0)
    los = (-math.tan(t.angle_y_rad), math.tan(t.angle_x_rad), 1.0)
    scale = t.distance_m / math.sqrt(sum(v * v for v in los))
    ned = rotation_body_to_ned(0.1, -0.15, 0.7) @ [v * scale for v in los]
    assert (t.frame, t.position_valid) == (mav.MAV_FRAME_BODY_FRD, 0)
    assert ned + tel.position_ned_m == pytest.approx([1.3, 1.8, 0.0], abs=1e-9)


def test_a_lockstep_flight_hands_its_descent_to_the_precision_landing() -> None:
    """``simbridge fly --precision-landing``: the same hand-over on simulated time; PX4 holds
    2 s over the target before it descends, so the landing takes that much longer."""
    track = builtin_track()
    own = compute_metrics(fly_preset(track, LockstepParams(), "redline"))
    precise = compute_metrics(fly_preset(track, LockstepParams(precision_landing=True),
                                         "redline"))
    assert precise.success and precise.landing_error_m < 0.02
    grew = precise.time_in_state_s["LANDING"] - own.time_in_state_s["LANDING"]
    assert grew == pytest.approx(2.0, abs=0.3)
