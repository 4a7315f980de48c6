"""PX4's multicopter cascade with its default gains: position P (+ a target's feed-forward
velocity) -> velocity PID -> acceleration -> thrust vector with tilt limit -> attitude P -> rate
PID. Its gains are
:class:`~simbridge.vehicle.controller_params.CascadeParams`; the rate PIDs' normalised torque is
scaled for the vehicle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from math import asin, atan2, cos, sin, sqrt

from simbridge.vehicle.controller_params import CascadeParams
from simbridge.vehicle.feed_forward import add_within
from simbridge.vehicle.pid import PidAxes
from simbridge.vehicle.quadrotor import KinematicState, MamboParams, Mixer
from simbridge.vehicle.rotation import AttitudeTerms, attitude_terms


@dataclass(frozen=True, slots=True)
class CascadeGains:
    """The parameters and the vehicle as the constants of one update. Every clip is a
    ``(*_min, *_max)`` pair and the limits compared with squares are squared, so an update
    negates and squares no constant (1.5 % of an update, ``redline-bench-controller``)."""

    xy_p: float
    xy_v_max: float
    xy_v_max2: float  # its square
    z_p: float
    z_v_min: float  # -MPC_Z_VEL_MAX_UP: down is positive
    z_v_max: float  # MPC_Z_VEL_MAX_DN
    gravity: float
    a_max: float  # m/s^2: full-throttle specific thrust
    a_max2: float  # its square
    a_min: float  # m/s^2: MPC_THR_MIN of it
    tan_tilt_max: float
    roll_p: float
    pitch_p: float
    yaw_p: float
    roll_rate_min: float
    roll_rate_max: float
    pitch_rate_min: float
    pitch_rate_max: float
    yaw_rate_min: float
    yaw_rate_max: float
    mass_kg: float
    roll_torque_n_m: float  # normalised torque 1: two rotors at full thrust, two stopped
    pitch_torque_n_m: float  # (PX4's allocator normalisation)
    yaw_torque_n_m: float

    @classmethod
    def of(cls, p: CascadeParams, vehicle: MamboParams) -> CascadeGains:
        a_max = 4.0 * vehicle.max_thrust_per_rotor_n / vehicle.mass_kg
        lever = vehicle.arm_m * math.sqrt(0.5)
        tmax = vehicle.max_thrust_per_rotor_n
        (roll_p, pitch_p, yaw_p), (mr, mp, my) = p.attitude_p, p.rate_max_rad_s
        return cls(
            xy_p=p.xy_p, xy_v_max=p.xy_speed_max_m_s,
            xy_v_max2=p.xy_speed_max_m_s * p.xy_speed_max_m_s,
            z_p=p.z_p, z_v_min=-p.z_speed_up_max_m_s, z_v_max=p.z_speed_down_max_m_s,
            gravity=vehicle.gravity_m_s2, a_max=a_max, a_max2=a_max * a_max,
            a_min=p.thrust_min_fraction * a_max, tan_tilt_max=math.tan(p.tilt_max_rad),
            roll_p=roll_p, pitch_p=pitch_p, yaw_p=yaw_p,
            roll_rate_min=-mr, roll_rate_max=mr, pitch_rate_min=-mp, pitch_rate_max=mp,
            yaw_rate_min=-my, yaw_rate_max=my,
            mass_kg=vehicle.mass_kg,
            roll_torque_n_m=2.0 * tmax * lever, pitch_torque_n_m=2.0 * tmax * lever,
            yaw_torque_n_m=2.0 * tmax * vehicle.yaw_torque_per_thrust_m,
        )  # fmt: skip


class CascadeController:
    """See the module docstring; a :class:`~simbridge.vehicle.controller.PositionController`."""

    __slots__ = ("_started", "gains", "mixer", "params", "rate", "vel")

    def __init__(self, params: CascadeParams, vehicle: MamboParams) -> None:
        self.params = params
        self.gains = CascadeGains.of(params, vehicle)
        self.mixer = Mixer(vehicle)
        z_vel_pi = (params.z_vel_pid[0], params.z_vel_pid[1], 0.0)  # no D: MPC_Z_VEL_D_ACC unused
        self.vel = PidAxes(params.xy_vel_pid, params.xy_vel_pid, z_vel_pi, params.vel_i_max_m_s2)
        self.rate = PidAxes(
            params.roll_rate_pid, params.pitch_rate_pid, params.yaw_rate_pid, params.rate_i_max
        )
        self.reset()

    def reset(self) -> None:
        self.vel.reset()
        self.rate.reset()
        self._started = False  # the first update takes its measurements as the last ones

    def _start(self, state: KinematicState) -> None:
        self.vel.hold(state.vn_m_s, state.ve_m_s, state.vd_m_s)
        self.rate.hold(state.p_rad_s, state.q_rad_s, state.r_rad_s)
        self._started = True

    def update(
        self, dt_s: float, state: KinematicState, target_position_ned_m: tuple[float, float, float],
        target_yaw_rad: float, target_velocity_ned_m_s: tuple[float, float, float] | None = None,
        attitude: AttitudeTerms | None = None,
    ) -> tuple[float, float, float, float]:  # fmt: skip
        if not self._started:
            self._start(state)
        g = self.gains
        tn, te, td = target_position_ned_m
        inv_dt = 1.0 / dt_s

        # Position P (+ the feed-forward) -> velocity setpoint, limited.
        xy_p = g.xy_p
        sn = xy_p * (tn - state.n_m)
        se = xy_p * (te - state.e_m)
        sd = g.z_p * (td - state.d_m)
        if target_velocity_ned_m_s is None:
            sh2 = sn * sn + se * se
            if sh2 > g.xy_v_max2:
                k = g.xy_v_max / sqrt(sh2)
                sn *= k
                se *= k
        else:
            fn, fe, fd = target_velocity_ned_m_s
            sn, se = add_within(sn, se, fn, fe, g.xy_v_max)
            sd += fd
        sd = g.z_v_max if sd > g.z_v_max else (g.z_v_min if sd < g.z_v_min else sd)

        # Velocity PID -> acceleration setpoint (D on the measured velocity's derivative).
        an, ae, ad = self.vel.step(
            sn, se, sd, state.vn_m_s, state.ve_m_s, state.vd_m_s, dt_s, inv_dt
        )

        # Acceleration -> thrust vector: vertical has priority, then the tilt limit.
        a_max = g.a_max
        w = g.gravity - ad  # upward specific thrust
        w = a_max if w > a_max else (g.a_min if w < g.a_min else w)
        h2 = an * an + ae * ae
        h_max = w * g.tan_tilt_max
        h_max2 = h_max * h_max
        w2 = w * w
        h_room2 = g.a_max2 - w2
        if h_max2 > h_room2:
            h_max = sqrt(h_room2) if h_room2 > 0.0 else 0.0
            h_max2 = h_max * h_max
        if h2 > h_max2:
            k = h_max / sqrt(h2)
            an *= k
            ae *= k
            h2 = an * an + ae * ae
        f = sqrt(h2 + w2)

        # Attitude setpoint (yaw frame) -> Euler-rate setpoint -> body-rate setpoint.
        roll, pitch, _, yaw_error, s, cy, sy = attitude or attitude_terms(
            state.qw, state.qx, state.qy, state.qz, target_yaw_rad
        )
        dr = g.roll_p * (asin((cy * ae - sy * an) / f) - roll)
        dp = g.pitch_p * (atan2(-(cy * an + sy * ae), w) - pitch)
        dy = g.yaw_p * yaw_error
        sr, cr = sin(roll), cos(roll)
        cpit = cos(pitch)
        wp = dr - s * dy  # s = sin(pitch)
        wq = cr * dp + sr * cpit * dy
        wr = cr * cpit * dy - sr * dp
        lo, hi = g.roll_rate_min, g.roll_rate_max
        wp = hi if wp > hi else (lo if wp < lo else wp)
        lo, hi = g.pitch_rate_min, g.pitch_rate_max
        wq = hi if wq > hi else (lo if wq < lo else wq)
        lo, hi = g.yaw_rate_min, g.yaw_rate_max
        wr = hi if wr > hi else (lo if wr < lo else wr)

        # Rate PID (normalised torque, PX4 units) -> torques.
        ux, uy, uz = self.rate.step(
            wp, wq, wr, state.p_rad_s, state.q_rad_s, state.r_rad_s, dt_s, inv_dt
        )
        ux = 1.0 if ux > 1.0 else (-1.0 if ux < -1.0 else ux)
        uy = 1.0 if uy > 1.0 else (-1.0 if uy < -1.0 else uy)
        uz = 1.0 if uz > 1.0 else (-1.0 if uz < -1.0 else uz)

        # Collective: the thrust vector's magnitude.
        return self.mixer.mix(
            g.mass_kg * f, ux * g.roll_torque_n_m, uy * g.pitch_torque_n_m, uz * g.yaw_torque_n_m
        )
