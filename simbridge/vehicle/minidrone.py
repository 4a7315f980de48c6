"""The MathWorks Parrot Minidrone controller the competition flew (docs/algorithm.md): position
error -> roll/pitch reference in the yaw frame, attitude PID -> torques, altitude PID + gravity
feed-forward -> thrust. A target's velocity turns the D terms' velocity into the velocity error
(docs/algorithm.md, 'Velocity feed-forward'). Its gains are
:class:`~simbridge.vehicle.controller_params.MinidroneParams`.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import sqrt

from simbridge.vehicle.controller_params import MinidroneParams
from simbridge.vehicle.feed_forward import add_within
from simbridge.vehicle.quadrotor import KinematicState, MamboParams, Mixer
from simbridge.vehicle.rotation import AttitudeTerms, attitude_terms


@dataclass(frozen=True, slots=True)
class MinidroneGains:
    """The parameters and the vehicle as the constants of one update. Every clip is a
    ``(*_min, *_max)`` pair and the lead clip is also squared, so an update negates and squares
    no constant (1.5 % of an update, ``redline-bench-controller``)."""

    lead_max_m: float  # the lead clip, v_max * D / P, is the speed limit
    lead_max2_m2: float
    xy_v_max: float  # m/s: the position loop's own speed with a feed-forward, the same speed
    ff_v_max: float  # m/s: the loop's speed plus the feed-forward, at most this
    z_v_min: float  # m/s, down positive: a feed-forward's vertical limits, the climb and
    z_v_max: float  # descent speeds
    xy_p: float
    xy_d: float
    tilt_min_rad: float
    tilt_max_rad: float
    roll_p: float
    roll_i: float
    roll_d: float
    roll_i_min: float
    roll_i_max: float  # bound of the roll integrator (error x time): attitude_i_max / I
    pitch_p: float
    pitch_i: float
    pitch_d: float
    pitch_i_min: float
    pitch_i_max: float
    yaw_p: float
    yaw_d: float
    z_p: float
    z_i: float
    z_d: float
    z_err_min_m: float  # the height-error clip, -v_down * D_z / P_z, is the descent limit
    z_err_max_m: float  # and v_up * D_z / P_z the climb limit
    z_i_band_min_m: float  # the altitude integrator runs inside this band of height error
    z_i_band_max_m: float
    z_i_min: float
    z_i_max: float  # bound of the altitude integrator: z_i_max_n / I_z
    weight_n: float
    thrust_max_n: float

    @classmethod
    def of(cls, p: MinidroneParams, vehicle: MamboParams) -> MinidroneGains:
        (rp, ri, rd), (pp, pi, pd), (zp, zi, zd) = p.roll_pid, p.pitch_pid, p.z_pid
        lead = p.xy_speed_max_m_s * p.xy_d_rad_m_s / p.xy_p_rad_m
        roll_i_max = p.attitude_i_max_n_m / ri if ri > 0 else 0.0
        pitch_i_max = p.attitude_i_max_n_m / pi if pi > 0 else 0.0
        z_i_max = p.z_i_max_n / zi if zi > 0 else 0.0
        return cls(
            lead_max_m=lead, lead_max2_m2=lead * lead, xy_v_max=p.xy_speed_max_m_s,
            ff_v_max=p.feed_forward_speed_max_m_s,
            z_v_min=-p.z_speed_up_max_m_s, z_v_max=p.z_speed_down_max_m_s,
            xy_p=p.xy_p_rad_m, xy_d=p.xy_d_rad_m_s,
            tilt_min_rad=-p.tilt_max_rad, tilt_max_rad=p.tilt_max_rad,
            roll_p=rp, roll_i=ri, roll_d=rd, roll_i_min=-roll_i_max, roll_i_max=roll_i_max,
            pitch_p=pp, pitch_i=pi, pitch_d=pd, pitch_i_min=-pitch_i_max, pitch_i_max=pitch_i_max,
            yaw_p=p.yaw_pd[0], yaw_d=p.yaw_pd[1],
            z_p=zp, z_i=zi, z_d=zd,
            z_err_min_m=-(p.z_speed_down_max_m_s * zd / zp),
            z_err_max_m=p.z_speed_up_max_m_s * zd / zp,
            z_i_band_min_m=-p.z_i_band_m, z_i_band_max_m=p.z_i_band_m,
            z_i_min=-z_i_max, z_i_max=z_i_max,
            weight_n=vehicle.weight_n,
            thrust_max_n=p.thrust_max_fraction * 4.0 * vehicle.max_thrust_per_rotor_n,
        )  # fmt: skip


class MinidroneController:
    """See the module docstring; a :class:`~simbridge.vehicle.controller.PositionController`."""

    __slots__ = ("gains", "i_pitch", "i_roll", "i_z", "mixer", "params")

    def __init__(self, params: MinidroneParams, vehicle: MamboParams) -> None:
        self.params = params
        self.gains = MinidroneGains.of(params, vehicle)
        self.mixer = Mixer(vehicle)
        self.reset()

    def reset(self) -> None:
        self.i_roll = self.i_pitch = self.i_z = 0.0

    def update(
        self, dt_s: float, state: KinematicState, target_position_ned_m: tuple[float, float, float],
        target_yaw_rad: float, target_velocity_ned_m_s: tuple[float, float, float] | None = None,
        attitude: AttitudeTerms | None = None,
    ) -> tuple[float, float, float, float]:  # fmt: skip
        g = self.gains
        roll, pitch, _, yaw_error, _, cy, sy = attitude or attitude_terms(
            state.qw, state.qx, state.qy, state.qz, target_yaw_rad
        )
        tn, te, td = target_position_ned_m

        # Position -> roll/pitch reference in the yaw frame; the lead clip is the speed limit.
        en = tn - state.n_m
        ee = te - state.e_m
        vn, ve, vd = state.vn_m_s, state.ve_m_s, state.vd_m_s
        kxy, dxy = g.xy_p, g.xy_d
        if target_velocity_ned_m_s is None:
            lead2 = en * en + ee * ee
            if lead2 > g.lead_max2_m2:
                k = g.lead_max_m / sqrt(lead2)
                en *= k
                ee *= k
        else:  # the D terms damp the velocity error; the loop's own speed, P / D x the error,
            # within the lead clip's speed, keeps priority within the feed-forward's limit
            # (docs/algorithm.md, 'Velocity feed-forward')
            fn, fe, fd = target_velocity_ned_m_s
            r = kxy / dxy
            sn, se = add_within(r * en, r * ee, fn, fe, g.ff_v_max)
            en, ee = (sn - fn) / r, (se - fe) / r
            vn -= fn
            ve -= fe
            vd -= g.z_v_max if fd > g.z_v_max else (g.z_v_min if fd < g.z_v_min else fd)
        lo, hi = g.tilt_min_rad, g.tilt_max_rad
        ref = dxy * (cy * vn + sy * ve) - kxy * (cy * en + sy * ee)  # pitch: forward = nose down
        pitch_ref = hi if ref > hi else (lo if ref < lo else ref)
        ref = kxy * (cy * ee - sy * en) - dxy * (cy * ve - sy * vn)  # roll: right = right down
        roll_ref = hi if ref > hi else (lo if ref < lo else ref)

        # Attitude PID (D on the body rates) -> torques; the integrators hold error x time.
        er = roll_ref - roll
        i = self.i_roll + er * dt_s
        lo, hi = g.roll_i_min, g.roll_i_max
        self.i_roll = i = hi if i > hi else (lo if i < lo else i)
        tau_x = g.roll_p * er + g.roll_i * i - g.roll_d * state.p_rad_s
        ep = pitch_ref - pitch
        i = self.i_pitch + ep * dt_s
        lo, hi = g.pitch_i_min, g.pitch_i_max
        self.i_pitch = i = hi if i > hi else (lo if i < lo else i)
        tau_y = g.pitch_p * ep + g.pitch_i * i - g.pitch_d * state.q_rad_s
        tau_z = g.yaw_p * yaw_error - g.yaw_d * state.r_rad_s

        # Altitude PID around the hover thrust (gravity feed-forward); error clip = climb limit.
        eh = state.d_m - td  # height error, positive when the target is above
        if eh > g.z_err_max_m:
            eh = g.z_err_max_m
        elif eh < g.z_err_min_m:
            eh = g.z_err_min_m
        i = self.i_z
        if g.z_i_band_min_m < eh < g.z_i_band_max_m:  # anti-windup: integrate near the target
            i += eh * dt_s
            lo, hi = g.z_i_min, g.z_i_max
            self.i_z = i = hi if i > hi else (lo if i < lo else i)
        thrust = g.weight_n + g.z_p * eh + g.z_i * i + g.z_d * vd
        top = g.thrust_max_n
        thrust = top if thrust > top else (0.0 if thrust < 0.0 else thrust)
        return self.mixer.mix(thrust, tau_x, tau_y, tau_z)
