"""The position controllers' parameters: the limits both share (:class:`ControllerParams`), the
MathWorks Minidrone gains (:class:`MinidroneParams`), PX4's defaults (:class:`CascadeParams`),
and the presets by name (:func:`controller_preset`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

CONTROLLER_PRESETS = ("simulink", "px4")


class ControllerError(ValueError):
    """Unknown controller preset or an out-of-range gain."""


@dataclass(frozen=True)
class ControllerParams:
    """Limits shared by both controller structures."""

    name: str = "custom"
    xy_speed_max_m_s: float = 1.0  # horizontal speed limit
    z_speed_up_max_m_s: float = 1.0  # climb-rate limit
    z_speed_down_max_m_s: float = 1.0  # descent-rate limit
    tilt_max_rad: float = math.radians(20.0)  # roll/pitch (thrust-vector tilt) limit

    def __post_init__(self) -> None:
        if min(self.xy_speed_max_m_s, self.z_speed_up_max_m_s, self.z_speed_down_max_m_s) <= 0:
            raise ControllerError(f"{self.name}: speed limits must be > 0")
        if not 0 < self.tilt_max_rad < math.radians(80):
            raise ControllerError(f"{self.name}: tilt_max_rad must be in (0, 80 deg)")


@dataclass(frozen=True)
class MinidroneParams(ControllerParams):
    """MathWorks Parrot Minidrone controller (gains: docs/algorithm.md, the competition model)."""

    name: str = "simulink"
    xy_speed_max_m_s: float = 0.6  # ours: the lead is clipped to v_max * D / P (0.25 m);
    # the paper flies at 0.25-0.4 m/s, and a larger lead makes this underdamped loop overshoot
    # A target's feed-forward velocity may take the speed up to this: the position loop's part
    # stays within xy_speed_max_m_s, as PX4 and ArduPilot fly a feed-forward up to the
    # vehicle's own limit (ours: the redline trajectory's 0.7 m/s; docs/algorithm.md)
    feed_forward_speed_max_m_s: float = 0.7
    z_speed_up_max_m_s: float = 1.0  # ours, via an altitude-error clip of v_max * D_z / P_z
    z_speed_down_max_m_s: float = 1.0  # ours, same
    tilt_max_rad: float = math.radians(20.0)  # ours: the small-angle range the gains assume
    xy_p_rad_m: float = 0.24  # position error -> roll/pitch reference (Minidrone model)
    xy_d_rad_m_s: float = 0.1  # velocity -> roll/pitch reference (Minidrone model)
    roll_pid: tuple[float, float, float] = (0.013, 0.01, 0.002)  # N m per rad, rad s, rad/s
    pitch_pid: tuple[float, float, float] = (0.011, 0.01, 0.003)  # same (Minidrone model)
    yaw_pd: tuple[float, float] = (0.004, 0.0012)  # N m per rad, per rad/s (Minidrone model)
    attitude_i_max_n_m: float = 0.002  # anti-windup of the attitude integrators (ours)
    z_pid: tuple[float, float, float] = (0.8, 0.24, 0.5)  # N per m, m s, m/s (Minidrone model)
    z_i_max_n: float = 0.3  # anti-windup of the altitude integrator, about half the weight (ours)
    z_i_band_m: float = 0.1  # the altitude integrator runs only within this error (ours: no
    # wind-up during a climb; a 10 % thrust error needs 8 cm of P, inside the band)
    thrust_max_fraction: float = 0.92  # of 4 x max rotor thrust (Minidrone model)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.feed_forward_speed_max_m_s < self.xy_speed_max_m_s:
            raise ControllerError(f"{self.name}: feed_forward_speed_max_m_s must be >= "
                                  "xy_speed_max_m_s")


@dataclass(frozen=True)
class CascadeParams(ControllerParams):
    """PX4 multicopter position/attitude/rate control defaults (PX4 v1.14 parameter files)."""

    name: str = "px4"
    xy_speed_max_m_s: float = 12.0  # MPC_XY_VEL_MAX
    z_speed_up_max_m_s: float = 3.0  # MPC_Z_VEL_MAX_UP
    z_speed_down_max_m_s: float = 1.5  # MPC_Z_VEL_MAX_DN
    tilt_max_rad: float = math.radians(45.0)  # MPC_TILTMAX_AIR
    xy_cruise_m_s: float = 5.0  # MPC_XY_CRUISE (reported; offboard uses MPC_XY_VEL_MAX)
    xy_p: float = 0.95  # MPC_XY_P, (m/s) per m
    xy_vel_pid: tuple[float, float, float] = (1.8, 0.4, 0.2)  # MPC_XY_VEL_{P,I,D}_ACC
    z_p: float = 1.0  # MPC_Z_P
    z_vel_pid: tuple[float, float, float] = (4.0, 2.0, 0.0)  # MPC_Z_VEL_{P,I,D}_ACC
    vel_i_max_m_s2: float = 3.0  # velocity-integrator clamp (ours; PX4 limits by thrust)
    thrust_min_fraction: float = 0.12  # MPC_THR_MIN, of 4 x max rotor thrust
    attitude_p: tuple[float, float, float] = (6.5, 6.5, 2.8)  # MC_ROLL_P, MC_PITCH_P, MC_YAW_P
    rate_max_rad_s: tuple[float, float, float] = (
        math.radians(220.0),
        math.radians(220.0),
        math.radians(200.0),
    )  # MC_ROLLRATE_MAX, MC_PITCHRATE_MAX, MC_YAWRATE_MAX
    roll_rate_pid: tuple[float, float, float] = (0.15, 0.2, 0.003)  # MC_ROLLRATE_{P,I,D}
    pitch_rate_pid: tuple[float, float, float] = (0.15, 0.2, 0.003)  # MC_PITCHRATE_{P,I,D}
    yaw_rate_pid: tuple[float, float, float] = (0.2, 0.1, 0.0)  # MC_YAWRATE_{P,I,D}
    rate_i_max: float = 0.3  # MC_RR_INT_LIM (normalised torque)
    # PX4's rate PIDs output normalised torque; 1 is taken as the torque of two rotors at full
    # thrust and two stopped (PX4's allocator normalisation), which scales them for the Mambo.


def controller_preset(name: str) -> ControllerParams:
    """The controller parameters of a preset: ``"simulink"`` or ``"px4"``."""
    if name == "simulink":
        return MinidroneParams()
    if name == "px4":
        return CascadeParams()
    raise ControllerError(
        f"unknown controller preset {name!r}; choose one of: {', '.join(CONTROLLER_PRESETS)}"
    )
