"""Position controllers of the simulated autopilot: target position and yaw in, rotor thrusts out.

Two presets, chosen by name with :func:`controller_preset`:

- ``"simulink"``: the structure and gains of the MathWorks Parrot Minidrone controller the
  competition flew (ALGORITHM.md): position error -> roll/pitch reference (P 0.24 rad/m, D 0.1
  rad/(m/s), in the yaw frame), attitude PID -> torques, altitude PID + gravity feed-forward ->
  thrust, total thrust <= 0.92 of the rotors' maximum. Its steady speed behind a carrot held
  ``lead`` metres ahead is about (P / D) * lead = 2.4 * lead: slow, like the paper's drone.
- ``"px4"``: PX4's multicopter cascade with its default gains (position P -> velocity PID ->
  acceleration -> thrust vector with tilt limit -> attitude P -> rate PID).

Both hold yaw at the target yaw, limit speed and tilt, and run every physics step. All state is
scalar floats (see :mod:`simbridge.vehicle.quadrotor` for why).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

from simbridge.vehicle.quadrotor import KinematicState, MamboParams, Mixer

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
    """MathWorks Parrot Minidrone controller (gains from ALGORITHM.md, the competition model)."""

    name: str = "simulink"
    xy_speed_max_m_s: float = 0.6  # ours: the lead is clipped to v_max * D / P (0.25 m);
    # the paper flies at 0.25-0.4 m/s, and a larger lead makes this underdamped loop overshoot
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


def _clip(v: float, lim: float) -> float:
    return lim if v > lim else (-lim if v < -lim else v)


def _wrap(a: float) -> float:
    """Angle to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class PositionController(ABC):
    """Target position (NED) and yaw -> four rotor thrust commands (N), one call per step."""

    def __init__(self, params: ControllerParams, vehicle: MamboParams) -> None:
        self.params = params
        self.vehicle = vehicle
        self.mixer = Mixer(vehicle)
        self.reset()

    @staticmethod
    def create(params: ControllerParams | str, vehicle: MamboParams) -> PositionController:
        """The controller for ``params`` (or a preset name)."""
        p = controller_preset(params) if isinstance(params, str) else params
        if isinstance(p, MinidroneParams):
            return MinidroneController(p, vehicle)
        if isinstance(p, CascadeParams):
            return CascadeController(p, vehicle)
        raise ControllerError(
            f"{type(p).__name__} names no controller structure: "
            "use MinidroneParams or CascadeParams"
        )

    @abstractmethod
    def reset(self) -> None:
        """Forget integrators and derivative history (call while the vehicle sits on the floor)."""

    @abstractmethod
    def update(
        self,
        dt_s: float,
        state: KinematicState,
        target_position_ned_m: tuple[float, float, float],
        target_yaw_rad: float,
    ) -> tuple[float, float, float, float]:
        """Rotor thrust commands for the next ``dt_s``."""


class MinidroneController(PositionController):
    """The MathWorks Minidrone structure (see the module docstring)."""

    params: MinidroneParams

    def __init__(self, params: MinidroneParams, vehicle: MamboParams) -> None:
        super().__init__(params, vehicle)
        p = params
        zp, zi, zd = p.z_pid
        # Per-step constants, unpacked once (attribute lookups dominate a scalar update).
        self._k = (
            p.xy_speed_max_m_s * p.xy_d_rad_m_s / p.xy_p_rad_m,  # lead clip = speed limit
            p.xy_p_rad_m, p.xy_d_rad_m_s, p.tilt_max_rad,
            *p.roll_pid, p.attitude_i_max_n_m / p.roll_pid[1] if p.roll_pid[1] > 0 else 0.0,
            *p.pitch_pid, p.attitude_i_max_n_m / p.pitch_pid[1] if p.pitch_pid[1] > 0 else 0.0,
            *p.yaw_pd,
            zp, zi, zd,
            p.z_speed_up_max_m_s * zd / zp, p.z_speed_down_max_m_s * zd / zp,  # error clips
            p.z_i_band_m, p.z_i_max_n / zi if zi > 0 else 0.0,
            vehicle.weight_n, p.thrust_max_fraction * 4.0 * vehicle.max_thrust_per_rotor_n,
        )  # fmt: skip

    def reset(self) -> None:
        self.i_roll = self.i_pitch = self.i_z = 0.0

    def update(
        self,
        dt_s: float,
        state: KinematicState,
        target_position_ned_m: tuple[float, float, float],
        target_yaw_rad: float,
    ) -> tuple[float, float, float, float]:
        (lead_max, kxy, dxy, tilt, rp, ri, rd, ri_max, pp, pi, pd, pi_max, yp, yd,
         zp, zi, zd, z_up, z_dn, z_band, zi_max, weight, thrust_max) = self._k  # fmt: skip
        qw, qx, qy, qz = state.qw, state.qx, state.qy, state.qz
        roll = math.atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
        s = 2.0 * (qw * qy - qz * qx)
        pitch = math.asin(1.0 if s > 1.0 else (-1.0 if s < -1.0 else s))
        hx = 1.0 - 2.0 * (qy * qy + qz * qz)
        hy = 2.0 * (qw * qz + qx * qy)
        yaw = math.atan2(hy, hx)
        tn, te, td = target_position_ned_m

        # Position -> roll/pitch reference in the yaw frame; the lead clip is the speed limit.
        en = tn - state.n_m
        ee = te - state.e_m
        lead2 = en * en + ee * ee
        if lead2 > lead_max * lead_max:
            k = lead_max / math.sqrt(lead2)
            en *= k
            ee *= k
        hn = 1.0 / math.sqrt(hx * hx + hy * hy)
        cy, sy = hx * hn, hy * hn
        vn, ve = state.vn_m_s, state.ve_m_s
        ref = dxy * (cy * vn + sy * ve) - kxy * (cy * en + sy * ee)  # pitch: forward = nose down
        pitch_ref = tilt if ref > tilt else (-tilt if ref < -tilt else ref)
        ref = kxy * (cy * ee - sy * en) - dxy * (cy * ve - sy * vn)  # roll: right = right down
        roll_ref = tilt if ref > tilt else (-tilt if ref < -tilt else ref)

        # Attitude PID (D on the body rates) -> torques.
        er = roll_ref - roll
        i = self.i_roll + er * dt_s
        self.i_roll = i = ri_max if i > ri_max else (-ri_max if i < -ri_max else i)
        tau_x = rp * er + ri * i - rd * state.p_rad_s
        ep = pitch_ref - pitch
        i = self.i_pitch + ep * dt_s
        self.i_pitch = i = pi_max if i > pi_max else (-pi_max if i < -pi_max else i)
        tau_y = pp * ep + pi * i - pd * state.q_rad_s
        ey = (target_yaw_rad - yaw + math.pi) % (2.0 * math.pi) - math.pi
        tau_z = yp * ey - yd * state.r_rad_s

        # Altitude PID around the hover thrust (gravity feed-forward); error clip = climb limit.
        eh = state.d_m - td  # height error, positive when the target is above
        if eh > z_up:
            eh = z_up
        elif eh < -z_dn:
            eh = -z_dn
        i = self.i_z
        if -z_band < eh < z_band:  # anti-windup: integrate near the target only
            i += eh * dt_s
            self.i_z = i = zi_max if i > zi_max else (-zi_max if i < -zi_max else i)
        thrust = weight + zp * eh + zi * i + zd * state.vd_m_s
        thrust = thrust_max if thrust > thrust_max else (0.0 if thrust < 0.0 else thrust)
        return self.mixer.mix(thrust, tau_x, tau_y, tau_z)


class CascadeController(PositionController):
    """PX4's cascade (see the module docstring); rate gains scaled for the vehicle."""

    params: CascadeParams

    def __init__(self, params: CascadeParams, vehicle: MamboParams) -> None:
        super().__init__(params, vehicle)
        p = params
        a_max = 4.0 * vehicle.max_thrust_per_rotor_n / vehicle.mass_kg  # full-throttle accel
        # Normalised torque 1 = two rotors full, two stopped (PX4 allocator normalisation).
        lever = vehicle.arm_m * math.sqrt(0.5)
        tmax = vehicle.max_thrust_per_rotor_n
        self._k = (
            p.xy_p, p.xy_speed_max_m_s, p.z_p, p.z_speed_up_max_m_s, p.z_speed_down_max_m_s,
            *p.xy_vel_pid, p.z_vel_pid[0], p.z_vel_pid[1], p.vel_i_max_m_s2,
            vehicle.gravity_m_s2, a_max, p.thrust_min_fraction * a_max,
            math.tan(p.tilt_max_rad),
            *p.attitude_p, *p.rate_max_rad_s,
            *p.roll_rate_pid, *p.pitch_rate_pid, *p.yaw_rate_pid, p.rate_i_max,
            vehicle.mass_kg,
            2.0 * tmax * lever, 2.0 * tmax * lever, 2.0 * tmax * vehicle.yaw_torque_per_thrust_m,
        )  # fmt: skip

    def reset(self) -> None:
        self.i_vn = self.i_ve = self.i_vd = 0.0
        self.i_p = self.i_q = self.i_r = 0.0
        self._prev: tuple[float, float, float, float, float] | None = None

    def update(
        self,
        dt_s: float,
        state: KinematicState,
        target_position_ned_m: tuple[float, float, float],
        target_yaw_rad: float,
    ) -> tuple[float, float, float, float]:
        (xy_p, xy_vmax, z_p, z_up, z_dn, vp, vi, vd_gain, zvp, zvi, vi_max, g, a_max, a_min,
         tan_tilt, kr, kpi, kya, mr, mp, my, rp, ri, rd, pp, pi, pd, yp, yi, yd, ri_max,
         mass, fx, fy, fz) = self._k  # fmt: skip
        tn, te, td = target_position_ned_m
        vn, ve, vd = state.vn_m_s, state.ve_m_s, state.vd_m_s
        bp, bq, br = state.p_rad_s, state.q_rad_s, state.r_rad_s
        prev = self._prev
        if prev is None:
            prev = (vn, ve, bp, bq, br)
        self._prev = (vn, ve, bp, bq, br)
        inv_dt = 1.0 / dt_s

        # Position P -> velocity setpoint, limited.
        sn = xy_p * (tn - state.n_m)
        se = xy_p * (te - state.e_m)
        sh2 = sn * sn + se * se
        if sh2 > xy_vmax * xy_vmax:
            k = xy_vmax / math.sqrt(sh2)
            sn *= k
            se *= k
        sd = z_p * (td - state.d_m)
        sd = z_dn if sd > z_dn else (-z_up if sd < -z_up else sd)

        # Velocity PID -> acceleration setpoint (D on the measured velocity's derivative).
        i = self.i_vn + vi * (sn - vn) * dt_s
        self.i_vn = i = vi_max if i > vi_max else (-vi_max if i < -vi_max else i)
        an = vp * (sn - vn) + i - vd_gain * (vn - prev[0]) * inv_dt
        i = self.i_ve + vi * (se - ve) * dt_s
        self.i_ve = i = vi_max if i > vi_max else (-vi_max if i < -vi_max else i)
        ae = vp * (se - ve) + i - vd_gain * (ve - prev[1]) * inv_dt
        i = self.i_vd + zvi * (sd - vd) * dt_s
        self.i_vd = i = vi_max if i > vi_max else (-vi_max if i < -vi_max else i)
        ad = zvp * (sd - vd) + i

        # Acceleration -> thrust vector: vertical has priority, then the tilt limit.
        w = g - ad  # upward specific thrust
        w = a_max if w > a_max else (a_min if w < a_min else w)
        h2 = an * an + ae * ae
        h_max = w * tan_tilt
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
        qw, qx, qy, qz = state.qw, state.qx, state.qy, state.qz
        roll = math.atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
        s = 2.0 * (qw * qy - qz * qx)
        pitch = math.asin(1.0 if s > 1.0 else (-1.0 if s < -1.0 else s))
        hx = 1.0 - 2.0 * (qy * qy + qz * qz)
        hy = 2.0 * (qw * qz + qx * qy)
        yaw = math.atan2(hy, hx)
        hn = 1.0 / math.sqrt(hx * hx + hy * hy)
        cy, sy = hx * hn, hy * hn
        dr = kr * (math.asin((cy * ae - sy * an) / f) - roll)
        dp = kpi * (math.atan2(-(cy * an + sy * ae), w) - pitch)
        dy = kya * ((target_yaw_rad - yaw + math.pi) % (2.0 * math.pi) - math.pi)
        sr, cr = math.sin(roll), math.cos(roll)
        cpit = math.cos(pitch)
        wp = dr - s * dy  # s = sin(pitch)
        wq = cr * dp + sr * cpit * dy
        wr = cr * cpit * dy - sr * dp
        wp = mr if wp > mr else (-mr if wp < -mr else wp)
        wq = mp if wq > mp else (-mp if wq < -mp else wq)
        wr = my if wr > my else (-my if wr < -my else wr)

        # Rate PID (normalised torque, PX4 units) -> torques.
        i = self.i_p + ri * (wp - bp) * dt_s
        self.i_p = i = ri_max if i > ri_max else (-ri_max if i < -ri_max else i)
        ux = rp * (wp - bp) + i - rd * (bp - prev[2]) * inv_dt
        i = self.i_q + pi * (wq - bq) * dt_s
        self.i_q = i = ri_max if i > ri_max else (-ri_max if i < -ri_max else i)
        uy = pp * (wq - bq) + i - pd * (bq - prev[3]) * inv_dt
        i = self.i_r + yi * (wr - br) * dt_s
        self.i_r = i = ri_max if i > ri_max else (-ri_max if i < -ri_max else i)
        uz = yp * (wr - br) + i - yd * (br - prev[4]) * inv_dt
        ux = 1.0 if ux > 1.0 else (-1.0 if ux < -1.0 else ux)
        uy = 1.0 if uy > 1.0 else (-1.0 if uy < -1.0 else uy)
        uz = 1.0 if uz > 1.0 else (-1.0 if uz < -1.0 else uz)

        # Collective: the thrust vector's magnitude.
        return self.mixer.mix(mass * f, ux * fx, uy * fy, uz * fz)
