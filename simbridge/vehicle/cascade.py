"""PX4's multicopter cascade with its default gains: position P -> velocity PID -> acceleration
-> thrust vector with tilt limit -> attitude P -> rate PID. Its gains are
:class:`~simbridge.vehicle.controller_params.CascadeParams`; the rate PIDs' normalised torque is
scaled for the vehicle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from simbridge.vehicle.controller_params import CascadeParams
from simbridge.vehicle.quadrotor import KinematicState, MamboParams, Mixer
from simbridge.vehicle.rotation import euler_terms, wrap_angle


class PidAxis:
    """One PID axis in PX4's form: the integrator holds the integral of ``ki e`` (within
    +-``i_max``), the derivative acts on the measurement."""

    __slots__ = ("i", "i_max", "kd", "ki", "kp")

    def __init__(self, gains: tuple[float, float, float], i_max: float) -> None:
        self.kp, self.ki, self.kd = gains
        self.i_max = i_max
        self.i = 0.0

    def step(self, e: float, d_measured: float, inv_dt: float, dt_s: float) -> float:
        """The output ``kp e + i - kd d_measured / dt`` for error ``e``, where ``d_measured`` is
        the measurement's change over the step."""
        i = self.i + self.ki * e * dt_s
        lim = self.i_max
        self.i = i = lim if i > lim else (-lim if i < -lim else i)
        return self.kp * e + i - self.kd * d_measured * inv_dt


@dataclass(frozen=True, slots=True)
class CascadeGains:
    """The parameters and the vehicle as the constants of one update."""

    xy_p: float
    xy_v_max: float
    z_p: float
    z_v_up: float
    z_v_down: float
    gravity: float
    a_max: float  # m/s^2: full-throttle specific thrust
    a_min: float  # m/s^2: MPC_THR_MIN of it
    tan_tilt_max: float
    roll_p: float
    pitch_p: float
    yaw_p: float
    roll_rate_max: float
    pitch_rate_max: float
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
        return cls(
            p.xy_p, p.xy_speed_max_m_s, p.z_p, p.z_speed_up_max_m_s, p.z_speed_down_max_m_s,
            vehicle.gravity_m_s2, a_max, p.thrust_min_fraction * a_max,
            math.tan(p.tilt_max_rad),
            *p.attitude_p, *p.rate_max_rad_s,
            vehicle.mass_kg,
            2.0 * tmax * lever, 2.0 * tmax * lever, 2.0 * tmax * vehicle.yaw_torque_per_thrust_m,
        )  # fmt: skip


class CascadeController:
    """See the module docstring; a :class:`~simbridge.vehicle.controller.PositionController`."""

    def __init__(self, params: CascadeParams, vehicle: MamboParams) -> None:
        self.params = params
        self.gains = CascadeGains.of(params, vehicle)
        self.mixer = Mixer(vehicle)
        i_max = params.vel_i_max_m_s2
        z_vel_pi = (params.z_vel_pid[0], params.z_vel_pid[1], 0.0)  # no D: MPC_Z_VEL_D_ACC unused
        self.vel_n = PidAxis(params.xy_vel_pid, i_max)
        self.vel_e = PidAxis(params.xy_vel_pid, i_max)
        self.vel_d = PidAxis(z_vel_pi, i_max)
        self.rate_p = PidAxis(params.roll_rate_pid, params.rate_i_max)
        self.rate_q = PidAxis(params.pitch_rate_pid, params.rate_i_max)
        self.rate_r = PidAxis(params.yaw_rate_pid, params.rate_i_max)
        self.reset()

    def reset(self) -> None:
        for axis in (self.vel_n, self.vel_e, self.vel_d, self.rate_p, self.rate_q, self.rate_r):
            axis.i = 0.0
        self._prev: tuple[float, float, float, float, float] | None = None

    def update(
        self, dt_s: float, state: KinematicState, target_position_ned_m: tuple[float, float, float],
        target_yaw_rad: float,
    ) -> tuple[float, float, float, float]:  # fmt: skip
        g = self.gains
        tn, te, td = target_position_ned_m
        vn, ve, vd = state.vn_m_s, state.ve_m_s, state.vd_m_s
        bp, bq, br = state.p_rad_s, state.q_rad_s, state.r_rad_s
        prev = self._prev
        if prev is None:
            prev = (vn, ve, bp, bq, br)
        self._prev = (vn, ve, bp, bq, br)
        inv_dt = 1.0 / dt_s

        # Position P -> velocity setpoint, limited.
        xy_p, v_max = g.xy_p, g.xy_v_max
        sn = xy_p * (tn - state.n_m)
        se = xy_p * (te - state.e_m)
        sh2 = sn * sn + se * se
        if sh2 > v_max * v_max:
            k = v_max / math.sqrt(sh2)
            sn *= k
            se *= k
        sd = g.z_p * (td - state.d_m)
        sd = g.z_v_down if sd > g.z_v_down else (-g.z_v_up if sd < -g.z_v_up else sd)

        # Velocity PID -> acceleration setpoint (D on the measured velocity's derivative).
        an = self.vel_n.step(sn - vn, vn - prev[0], inv_dt, dt_s)
        ae = self.vel_e.step(se - ve, ve - prev[1], inv_dt, dt_s)
        ad = self.vel_d.step(sd - vd, 0.0, inv_dt, dt_s)

        # Acceleration -> thrust vector: vertical has priority, then the tilt limit.
        a_max = g.a_max
        w = g.gravity - ad  # upward specific thrust
        w = a_max if w > a_max else (g.a_min if w < g.a_min else w)
        h2 = an * an + ae * ae
        h_max = w * g.tan_tilt_max
        h_room2 = a_max * a_max - w * w
        if h_max * h_max > h_room2:
            h_max = math.sqrt(h_room2) if h_room2 > 0.0 else 0.0
        if h2 > h_max * h_max:
            k = h_max / math.sqrt(h2)
            an *= k
            ae *= k
            h2 = an * an + ae * ae
        f = math.sqrt(h2 + w * w)

        # Attitude setpoint (yaw frame) -> Euler-rate setpoint -> body-rate setpoint.
        roll, pitch, yaw, s, cy, sy = euler_terms(state.qw, state.qx, state.qy, state.qz)
        dr = g.roll_p * (math.asin((cy * ae - sy * an) / f) - roll)
        dp = g.pitch_p * (math.atan2(-(cy * an + sy * ae), w) - pitch)
        dy = g.yaw_p * wrap_angle(target_yaw_rad - yaw)
        sr, cr = math.sin(roll), math.cos(roll)
        cpit = math.cos(pitch)
        wp = dr - s * dy  # s = sin(pitch)
        wq = cr * dp + sr * cpit * dy
        wr = cr * cpit * dy - sr * dp
        mr, mp, my = g.roll_rate_max, g.pitch_rate_max, g.yaw_rate_max
        wp = mr if wp > mr else (-mr if wp < -mr else wp)
        wq = mp if wq > mp else (-mp if wq < -mp else wq)
        wr = my if wr > my else (-my if wr < -my else wr)

        # Rate PID (normalised torque, PX4 units) -> torques.
        ux = self.rate_p.step(wp - bp, bp - prev[2], inv_dt, dt_s)
        uy = self.rate_q.step(wq - bq, bq - prev[3], inv_dt, dt_s)
        uz = self.rate_r.step(wr - br, br - prev[4], inv_dt, dt_s)
        ux = 1.0 if ux > 1.0 else (-1.0 if ux < -1.0 else ux)
        uy = 1.0 if uy > 1.0 else (-1.0 if uy < -1.0 else uy)
        uz = 1.0 if uz > 1.0 else (-1.0 if uz < -1.0 else uz)

        # Collective: the thrust vector's magnitude.
        return self.mixer.mix(
            g.mass_kg * f, ux * g.roll_torque_n_m, uy * g.pitch_torque_n_m, uz * g.yaw_torque_n_m
        )
