"""A target's velocity as the controllers' feed-forward (docs/algorithm.md, 'Velocity
feed-forward'): a moving target is tracked with much less lag, and the limits hold."""

from __future__ import annotations

import math

import pytest

from simbridge.vehicle.controller import create_controller
from simbridge.vehicle.controller_params import ControllerError, ControllerParams, MinidroneParams
from simbridge.vehicle.feed_forward import add_within
from simbridge.vehicle.quadrotor import MamboParams, Quadrotor

DT = 1.0 / 200


def _lag(preset: str, speed: float, feed_forward: bool, yaw: float = 0.4) -> float:
    """Mean distance from a target moving at ``speed`` (north-east, 30 deg, and climbing) to the
    vehicle over the last 2 s of 8 s."""
    params = MamboParams()
    v = Quadrotor(params, (0.0, 0.0, -1.0))
    v.t1 = v.t2 = v.t3 = v.t4 = params.hover_thrust_per_rotor_n
    c = create_controller(preset, params)
    vel = (speed * math.cos(0.5), speed * math.sin(0.5), -0.1)
    lags = []
    for k in range(round(8.0 / DT)):
        t = k * DT
        target = (vel[0] * t, vel[1] * t, -1.0 + vel[2] * t)
        v.step(DT, c.update(DT, v, target, yaw, vel if feed_forward else None))
        if t >= 6.0:
            lags.append(math.dist(target, (v.n_m, v.e_m, v.d_m)))
    return sum(lags) / len(lags)


@pytest.mark.parametrize(("preset", "speed"), [("simulink", 0.5), ("px4", 1.0)])
def test_a_moving_target_is_tracked_with_a_third_of_the_lag_or_less(
        preset: str, speed: float) -> None:
    without, with_ff = _lag(preset, speed, False), _lag(preset, speed, True)
    print(f"\n{preset} at {speed} m/s: lag {without:.3f} m position only, {with_ff:.3f} m "
          "with feed-forward")
    assert with_ff < without / 3


def _speeds(controller: str | ControllerParams, fast: float) -> list[float]:
    """The vehicle's speeds over 6 s behind a target (and feed-forward) moving at ``fast``."""
    params = MamboParams()
    v = Quadrotor(params, (0.0, 0.0, -1.0))
    v.t1 = v.t2 = v.t3 = v.t4 = params.hover_thrust_per_rotor_n
    c = create_controller(controller, params)
    speeds = []
    for k in range(round(6.0 / DT)):
        v.step(DT, c.update(DT, v, (fast * k * DT, 0.0, -1.0), 0.0, (fast, 0.0, 0.0)))
        speeds.append(math.hypot(v.vn_m_s, v.ve_m_s))
    return speeds


@pytest.mark.parametrize(("preset", "speed_max"), [
    ("simulink", MinidroneParams().feed_forward_speed_max_m_s), ("px4", 12.0)])
def test_a_feed_forward_faster_than_the_limit_is_flown_at_the_limit(
        preset: str, speed_max: float) -> None:
    speeds = _speeds(preset, 2.0 * speed_max)
    # the limit is on the velocity setpoint: the cascade's velocity loop overshoots it a little
    assert max(speeds) <= speed_max * (1.02 if preset == "simulink" else 1.15)
    assert speeds[-1] > 0.9 * speed_max


def test_the_minidrone_s_feed_forward_limit_is_its_own_and_no_lower_than_its_lead_clip(
        ) -> None:
    speeds = _speeds(MinidroneParams(feed_forward_speed_max_m_s=1.2), 2.4)
    assert max(speeds) <= 1.2 * 1.02 and speeds[-1] > 0.9 * 1.2  # past the 0.6 m/s lead clip
    with pytest.raises(ControllerError, match="feed_forward_speed_max_m_s"):
        MinidroneParams(feed_forward_speed_max_m_s=0.5)


def test_the_position_loop_keeps_priority_over_the_feed_forward_at_the_limit() -> None:
    assert add_within(0.3, 0.0, 0.0, 0.2, 1.0) == pytest.approx((0.3, 0.2))  # under: the sum
    n, e = add_within(0.6, 0.0, 0.0, 2.0, 1.0)  # over: the position part whole, then the rest
    assert (n, math.hypot(n, e)) == pytest.approx((0.6, 1.0))
    assert add_within(0.0, 3.0, 1.0, 0.0, 1.0) == pytest.approx((0.0, 1.0))  # no room left
