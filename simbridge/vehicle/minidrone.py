"""The MathWorks Parrot Minidrone controller the competition flew (docs/algorithm.md): position
error -> roll/pitch reference in the yaw frame, attitude PID -> torques, altitude PID + gravity
feed-forward -> thrust. Its gains are :class:`~simbridge.vehicle.controller_params.MinidroneParams`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from simbridge.vehicle.controller_params import MinidroneParams
from simbridge.vehicle.quadrotor import KinematicState, MamboParams, Mixer
from simbridge.vehicle.rotation import euler_terms, wrap_angle


@dataclass(frozen=True, slots=True)
class MinidroneGains:
    """The parameters and the vehicle as the constants of one update."""

    lead_max_m: float  # the lead clip, v_max * D / P, is the speed limit
    xy_p: float
    xy_d: float
    tilt_max_rad: float
    roll_p: float
    roll_i: float
    roll_d: float
    roll_i_max: float  # bound of the roll integrator (error x time): attitude_i_max / I
    pitch_p: float
    pitch_i: float
    pitch_d: float
    pitch_i_max: float
    yaw_p: float
    yaw_d: float
    z_p: float
    z_i: float
    z_d: float
    z_up_m: float  # the height-error clip, v_up * D_z / P_z, is the climb limit
    z_down_m: float  # the same for the descent
    z_i_band_m: float
    z_i_max: float  # bound of the altitude integrator: z_i_max_n / I_z
    weight_n: float
    thrust_max_n: float

    @classmethod
    def of(cls, p: MinidroneParams, vehicle: MamboParams) -> MinidroneGains:
        (rp, ri, rd), (pp, pi, pd), (zp, zi, zd) = p.roll_pid, p.pitch_pid, p.z_pid
        return cls(
            p.xy_speed_max_m_s * p.xy_d_rad_m_s / p.xy_p_rad_m, p.xy_p_rad_m, p.xy_d_rad_m_s,
            p.tilt_max_rad,
            rp, ri, rd, p.attitude_i_max_n_m / ri if ri > 0 else 0.0,
            pp, pi, pd, p.attitude_i_max_n_m / pi if pi > 0 else 0.0,
            *p.yaw_pd,
            zp, zi, zd, p.z_speed_up_max_m_s * zd / zp, p.z_speed_down_max_m_s * zd / zp,
            p.z_i_band_m, p.z_i_max_n / zi if zi > 0 else 0.0,
            vehicle.weight_n, p.thrust_max_fraction * 4.0 * vehicle.max_thrust_per_rotor_n,
        )  # fmt: skip


class MinidroneController:
    """See the module docstring; a :class:`~simbridge.vehicle.controller.PositionController`."""

    def __init__(self, params: MinidroneParams, vehicle: MamboParams) -> None:
        self.params = params
        self.gains = MinidroneGains.of(params, vehicle)
        self.mixer = Mixer(vehicle)
        self.reset()

    def reset(self) -> None:
        self.i_roll = self.i_pitch = self.i_z = 0.0

    def update(
        self, dt_s: float, state: KinematicState, target_position_ned_m: tuple[float, float, float],
        target_yaw_rad: float,
    ) -> tuple[float, float, float, float]:  # fmt: skip
        g = self.gains
        roll, pitch, yaw, _, cy, sy = euler_terms(state.qw, state.qx, state.qy, state.qz)
        tn, te, td = target_position_ned_m

        # Position -> roll/pitch reference in the yaw frame; the lead clip is the speed limit.
        en = tn - state.n_m
        ee = te - state.e_m
        lead2 = en * en + ee * ee
        lead_max = g.lead_max_m
        if lead2 > lead_max * lead_max:
            k = lead_max / math.sqrt(lead2)
            en *= k
            ee *= k
        vn, ve = state.vn_m_s, state.ve_m_s
        kxy, dxy, tilt = g.xy_p, g.xy_d, g.tilt_max_rad
        ref = dxy * (cy * vn + sy * ve) - kxy * (cy * en + sy * ee)  # pitch: forward = nose down
        pitch_ref = tilt if ref > tilt else (-tilt if ref < -tilt else ref)
        ref = kxy * (cy * ee - sy * en) - dxy * (cy * ve - sy * vn)  # roll: right = right down
        roll_ref = tilt if ref > tilt else (-tilt if ref < -tilt else ref)

        # Attitude PID (D on the body rates) -> torques; the integrators hold error x time.
        er = roll_ref - roll
        i = self.i_roll + er * dt_s
        lim = g.roll_i_max
        self.i_roll = i = lim if i > lim else (-lim if i < -lim else i)
        tau_x = g.roll_p * er + g.roll_i * i - g.roll_d * state.p_rad_s
        ep = pitch_ref - pitch
        i = self.i_pitch + ep * dt_s
        lim = g.pitch_i_max
        self.i_pitch = i = lim if i > lim else (-lim if i < -lim else i)
        tau_y = g.pitch_p * ep + g.pitch_i * i - g.pitch_d * state.q_rad_s
        tau_z = g.yaw_p * wrap_angle(target_yaw_rad - yaw) - g.yaw_d * state.r_rad_s

        # Altitude PID around the hover thrust (gravity feed-forward); error clip = climb limit.
        eh = state.d_m - td  # height error, positive when the target is above
        if eh > g.z_up_m:
            eh = g.z_up_m
        elif eh < -g.z_down_m:
            eh = -g.z_down_m
        i = self.i_z
        band = g.z_i_band_m
        if -band < eh < band:  # anti-windup: integrate near the target only
            i += eh * dt_s
            lim = g.z_i_max
            self.i_z = i = lim if i > lim else (-lim if i < -lim else i)
        thrust = g.weight_n + g.z_p * eh + g.z_i * i + g.z_d * state.vd_m_s
        top = g.thrust_max_n
        thrust = top if thrust > top else (0.0 if thrust < 0.0 else thrust)
        return self.mixer.mix(thrust, tau_x, tau_y, tau_z)
