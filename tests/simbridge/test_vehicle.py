"""The simulated Mambo and its position controllers: physics sanity, presets, limits."""

from __future__ import annotations

import math

import pytest

from simbridge.vehicle.controller import create_controller
from simbridge.vehicle.controller_params import (
    CascadeParams,
    ControllerError,
    MinidroneParams,
    controller_preset,
)
from simbridge.vehicle.quadrotor import MamboParams, Mixer, Quadrotor, VehicleError
from simbridge.vehicle.rotation import (
    euler_from_quaternion,
    quaternion_from_euler,
    rotation_from_quaternion,
)

RATE_HZ = 200
DT = 1.0 / RATE_HZ


def hovering(params: MamboParams, position: tuple[float, float, float]) -> Quadrotor:
    """A vehicle in the air at ``position`` with the rotors at hover thrust."""
    v = Quadrotor(params, position)
    v.t1 = v.t2 = v.t3 = v.t4 = params.hover_thrust_per_rotor_n
    return v


Sample = tuple[float, float, float, float, float, float]


def fly(
    preset: str,
    target: tuple[float, float, float],
    seconds: float,
    start: tuple[float, float, float] = (0.0, 0.0, -1.0),
    yaw: float = 0.0,
    rate_hz: int = RATE_HZ,
) -> list[Sample]:
    """Fly to ``target``; samples of (n, e, d, horizontal speed, tilt rad, yaw) every step."""
    params = MamboParams()
    v = hovering(params, start)
    c = create_controller(preset, params)
    dt = 1.0 / rate_hz
    out = []
    for _ in range(round(seconds * rate_hz)):
        v.step(dt, c.update(dt, v, target, yaw))
        roll, pitch, psi = euler_from_quaternion(*v.quaternion)
        tilt = math.acos(max(-1.0, min(1.0, math.cos(roll) * math.cos(pitch))))
        out.append((v.n_m, v.e_m, v.d_m, math.hypot(v.vn_m_s, v.ve_m_s), tilt, psi))
    return out


def settle_time(samples: list[Sample], goal: float, tol: float) -> float:
    """Last time the north position was outside goal +- tol."""
    for k in range(len(samples) - 1, -1, -1):
        if abs(samples[k][0] - goal) > tol:
            return (k + 1) * DT
    return 0.0


# ------------------------------------------------------------------ physics


def test_resting_on_the_floor_with_motors_off_stays_put() -> None:
    v = Quadrotor(MamboParams(), (0.3, -0.2, 0.0), yaw_rad=0.5)
    for _ in range(400):
        v.step(DT, (0.0, 0.0, 0.0, 0.0))
    assert v.position_ned_m == (0.3, -0.2, 0.0)
    assert v.on_ground
    assert euler_from_quaternion(*v.quaternion)[2] == pytest.approx(0.5)


def test_free_fall_takes_sqrt_2h_over_g_and_stops_at_the_floor() -> None:
    params = MamboParams()
    v = Quadrotor(params, (0.0, 0.0, -1.0))
    steps = 0
    while not v.on_ground:
        v.step(DT, (0.0, 0.0, 0.0, 0.0))
        steps += 1
    expected = math.sqrt(2 * 1.0 / params.gravity_m_s2)
    assert steps * DT == pytest.approx(expected, abs=0.02)  # drag slows it a little
    assert v.d_m == 0.0  # no penetration
    assert v.vd_m_s == 0.0


def test_thrust_below_weight_rests_above_weight_lifts_off() -> None:
    params = MamboParams()
    hover = params.hover_thrust_per_rotor_n
    v = Quadrotor(params)
    for _ in range(200):
        v.step(DT, (0.9 * hover,) * 4)
    assert v.d_m == 0.0 and v.on_ground
    for _ in range(200):
        v.step(DT, (1.2 * hover,) * 4)
    assert v.d_m < -0.05 and not v.on_ground


def test_motor_lag_reaches_63_percent_after_one_time_constant() -> None:
    params = MamboParams()
    v = Quadrotor(params, (0.0, 0.0, -5.0))
    steps = round(params.motor_time_constant_s / DT)
    for _ in range(steps):
        v.step(DT, (0.2, 0.2, 0.2, 0.2))
    assert v.t1 == pytest.approx(0.2 * (1 - math.exp(-1)), rel=1e-9)


def test_rotor_thrust_is_capped_at_its_maximum() -> None:
    params = MamboParams()
    v = Quadrotor(params, (0.0, 0.0, -5.0))
    for _ in range(200):
        v.step(DT, (5.0, 5.0, 5.0, 5.0))
    assert max(v.thrusts_n) <= params.max_thrust_per_rotor_n
    assert min(v.rotor_speeds_rad_s) > 0


def test_mixer_roll_torque_rolls_right_and_pitch_torque_pitches_up() -> None:
    params = MamboParams()
    mixer = Mixer(params)
    for tau, axis in (((2e-4, 0.0, 0.0), 0), ((0.0, 2e-4, 0.0), 1), ((0.0, 0.0, 2e-5), 2)):
        v = hovering(params, (0.0, 0.0, -2.0))
        for _ in range(20):
            v.step(DT, mixer.mix(params.weight_n, *tau))
        angles = euler_from_quaternion(*v.quaternion)
        assert angles[axis] > 1e-4, (tau, angles)  # roll right, nose up, yaw clockwise
        assert all(abs(a) < 1e-9 for i, a in enumerate(angles) if i != axis)


def test_mixer_keeps_rotors_in_range_when_saturated() -> None:
    params = MamboParams()
    top = params.max_thrust_per_rotor_n
    t = Mixer(params).mix(4 * top, 0.02, 0.0, 0.001)
    assert all(0.0 <= x <= top for x in t)
    assert (t[1] + t[2]) > (t[0] + t[3])  # the roll differential survives full thrust


def test_quaternion_euler_rotation_agree() -> None:
    q = quaternion_from_euler(0.1, -0.2, 2.5)
    assert euler_from_quaternion(*q) == pytest.approx((0.1, -0.2, 2.5))
    r = rotation_from_quaternion(*q)
    # body x axis (first column) points along the yaw heading, tilted by the pitch
    assert r[0][0] == pytest.approx(math.cos(2.5) * math.cos(-0.2))
    assert r[1][0] == pytest.approx(math.sin(2.5) * math.cos(-0.2))
    assert r[2][0] == pytest.approx(-math.sin(-0.2))


def test_bad_parameters_are_rejected_with_a_reason() -> None:
    with pytest.raises(VehicleError, match="cannot lift"):
        MamboParams(max_thrust_per_rotor_n=0.1)
    with pytest.raises(VehicleError, match="below"):
        Quadrotor(MamboParams(), (0.0, 0.0, 0.5))


# ------------------------------------------------------------------ controllers


def test_presets_by_name_and_unknown_name_lists_choices() -> None:
    assert isinstance(controller_preset("simulink"), MinidroneParams)
    assert isinstance(controller_preset("px4"), CascadeParams)
    simulink = controller_preset("simulink")
    assert isinstance(simulink, MinidroneParams) and simulink.xy_p_rad_m == 0.24
    assert controller_preset("px4").tilt_max_rad == pytest.approx(math.radians(45))
    with pytest.raises(ControllerError, match="simulink, px4"):
        controller_preset("ardupilot")


@pytest.mark.parametrize("preset", ["simulink", "px4"])
def test_hover_is_steady(preset: str) -> None:
    samples = fly(preset, (0.0, 0.0, -1.0), seconds=5.0)
    n, e, d = samples[-1][:3]
    assert max(abs(n), abs(e), abs(d + 1.0)) < 1e-6
    assert max(s[3] for s in samples) < 1e-6
    assert max(s[4] for s in samples) < 1e-6


def test_position_step_simulink_settles_slower_than_px4() -> None:
    sim = fly("simulink", (1.0, 0.0, -1.0), seconds=16.0)
    px4 = fly("px4", (1.0, 0.0, -1.0), seconds=16.0)
    t_sim = settle_time(sim, 1.0, 0.02)
    t_px4 = settle_time(px4, 1.0, 0.02)
    over_sim = max(s[0] for s in sim) - 1.0
    over_px4 = max(s[0] for s in px4) - 1.0
    print(
        f"\n1 m step: simulink settles (2 cm) in {t_sim:.2f} s, overshoot {over_sim * 100:.1f} cm;"
        f" px4 {t_px4:.2f} s, {over_px4 * 100:.1f} cm"
    )
    assert t_sim > t_px4 + 2.0
    assert abs(sim[-1][0] - 1.0) < 0.02 and abs(px4[-1][0] - 1.0) < 0.02
    # The Minidrone's P 0.24 / D 0.1 give a position loop damping of ~0.3: it overshoots.
    assert over_sim < 0.25
    assert over_px4 < 0.15
    assert max(abs(s[2] + 1.0) for s in sim + px4) < 0.03  # altitude held while moving


@pytest.mark.parametrize("lead_m", [0.05, 0.1])
def test_simulink_carrot_speed_is_about_p_over_d_times_lead(lead_m: float) -> None:
    params = MamboParams()
    v = hovering(params, (0.0, 0.0, -1.1))
    c = create_controller("simulink", params)
    for _ in range(round(15.0 * RATE_HZ)):
        v.step(DT, c.update(DT, v, (v.n_m + lead_m, v.e_m, -1.1), 0.0))
    speed = math.hypot(v.vn_m_s, v.ve_m_s)
    print(f"\nsimulink carrot {lead_m} m ahead: {speed:.3f} m/s ({speed / lead_m:.2f} x lead)")
    assert speed == pytest.approx(0.24 / 0.1 * lead_m, rel=0.1)
    if lead_m == 0.1:
        assert 0.2 < speed < 0.3  # the paper's drone: about 0.25 m/s


@pytest.mark.parametrize(
    ("preset", "speed_max", "tilt_max_deg"), [("simulink", 0.6, 20.0), ("px4", 12.0, 45.0)]
)
def test_speed_and_tilt_limits_hold_on_a_far_target(
    preset: str, speed_max: float, tilt_max_deg: float
) -> None:
    samples = fly(preset, (20.0, 10.0, -1.0), seconds=4.0)
    assert max(s[3] for s in samples) <= speed_max * 1.02
    assert max(s[4] for s in samples) <= math.radians(tilt_max_deg + 1.0)
    assert max(abs(s[2] + 1.0) for s in samples) < 0.15  # vertical keeps priority


@pytest.mark.parametrize("preset", ["simulink", "px4"])
def test_yaw_is_held_at_the_target_yaw(preset: str) -> None:
    samples = fly(preset, (0.5, -0.5, -1.0), seconds=10.0, yaw=0.7)
    assert samples[-1][5] == pytest.approx(0.7, abs=math.radians(0.5))
    assert samples[-1][:3] == pytest.approx((0.5, -0.5, -1.0), abs=0.03)  # NED, not body
    late = samples[len(samples) // 2 :]
    assert max(abs(s[5] - 0.7) for s in late) < math.radians(1.0)


@pytest.mark.parametrize("preset", ["simulink", "px4"])
def test_200_hz_matches_a_2_khz_reference(preset: str) -> None:
    """Justifies the 200 Hz default: the step is small enough for the dynamics."""
    ref = fly(preset, (1.0, 0.5, -1.5), seconds=4.0, rate_hz=2000)[9::10]
    run = fly(preset, (1.0, 0.5, -1.5), seconds=4.0, rate_hz=200)
    assert max(math.dist(a[:3], b[:3]) for a, b in zip(run, ref, strict=True)) < 0.006
