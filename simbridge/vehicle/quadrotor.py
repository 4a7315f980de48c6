"""A Parrot Mambo-class quadrotor as a 6-DOF rigid body, in plain Python floats.

Frames: position and velocity in local NED (north, east, down); attitude is the unit quaternion
(w, x, y, z) rotating body FRD (x forward, y right, z down) vectors into NED; body rates are
(p, q, r) about the body axes. The floor is the plane down = 0; flying means down < 0.

Rotors (PX4 quad-X numbering, seen from above): 1 front-right and 2 back-left spin
counter-clockwise, 3 front-left and 4 back-right clockwise. Each rotor's thrust follows its
command with a first-order lag; thrust acts along body -z.

Everything here is scalar float math on purpose: numpy costs about 1 us per call on a 3-vector,
which would dominate a step that must cost a few microseconds (the lockstep simulation has to run
at >= 50x real time with rendering and image processing on top).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

from simbridge.vehicle.rotation import quaternion_from_euler, yaw_from_quaternion


class VehicleError(ValueError):
    """A vehicle parameter or a step argument is out of range."""


@dataclass(frozen=True)
class MamboParams:
    """Physical parameters of the simulated vehicle (defaults: the Parrot Mambo)."""

    mass_kg: float = 0.063  # MathWorks Parrot Mambo parameters (docs/algorithm.md)
    inertia_kg_m2: tuple[float, float, float] = (5.82857e-5, 7.16914e-5, 1.0e-4)  # same source
    arm_m: float = 0.0624  # CoM to rotor axis, same source
    rotor_radius_m: float = 0.033  # same source (2 blades)
    thrust_coefficient: float = 0.0107  # Ct, same source; torque Cq = Ct * sqrt(Ct / 2)
    max_thrust_per_rotor_n: float = 0.33  # docs/algorithm.md: ~0.33 N, thrust-to-weight ~2.1
    motor_time_constant_s: float = 0.05  # first-order rotor lag, as PX4 SIH (docs/algorithm.md)
    air_density_kg_m3: float = 1.225  # ISA sea level; only used to report rotor speed
    gravity_m_s2: float = 9.81  # the value the MathWorks model uses
    drag_n_s_m: tuple[float, float] = (0.003, 0.003)  # linear (rotor) drag, horizontal and
    # vertical (ours: about 5 % of the Minidrone controller's velocity damping m*g*D = 0.06 N s/m,
    # so the carrot speed stays near its drag-free (P / D) * lead)
    angular_drag_n_m_s: float = 2.0e-6  # rotational damping per rad/s (ours, small)
    ground_friction: float = 0.6  # Coulomb friction coefficient of the feet on the floor (ours)

    def __post_init__(self) -> None:
        checks = (
            (self.mass_kg > 0, "mass_kg must be > 0"),
            (all(i > 0 for i in self.inertia_kg_m2), "inertia_kg_m2 entries must be > 0"),
            (self.arm_m > 0 and self.rotor_radius_m > 0, "arm_m and rotor_radius_m must be > 0"),
            (0 < self.thrust_coefficient < 1, "thrust_coefficient must be in (0, 1)"),
            (self.max_thrust_per_rotor_n > 0, "max_thrust_per_rotor_n must be > 0"),
            (
                4 * self.max_thrust_per_rotor_n > self.mass_kg * self.gravity_m_s2,
                "four rotors at max_thrust_per_rotor_n cannot lift mass_kg: raise the thrust",
            ),
            (self.motor_time_constant_s >= 0, "motor_time_constant_s must be >= 0"),
            (self.gravity_m_s2 > 0 and self.air_density_kg_m3 > 0, "gravity and density > 0"),
            (min(self.drag_n_s_m) >= 0 and self.angular_drag_n_m_s >= 0, "drag must be >= 0"),
            (self.ground_friction >= 0, "ground_friction must be >= 0"),
        )
        for ok, what in checks:
            if not ok:
                raise VehicleError(f"MamboParams: {what}")

    @property
    def torque_coefficient(self) -> float:
        """Cq = Ct * sqrt(Ct / 2) (MathWorks Mambo parameters)."""
        return self.thrust_coefficient * math.sqrt(self.thrust_coefficient / 2.0)

    @property
    def thrust_per_rad_s2(self) -> float:
        """k_f in T = k_f * omega^2 (N per (rad/s)^2), from Ct, air density and rotor size."""
        r = self.rotor_radius_m
        return self.thrust_coefficient * self.air_density_kg_m3 * math.pi * r**4

    @property
    def yaw_torque_per_thrust_m(self) -> float:
        """Rotor drag torque per newton of its thrust: (Cq / Ct) * rotor radius."""
        return self.torque_coefficient / self.thrust_coefficient * self.rotor_radius_m

    @property
    def weight_n(self) -> float:
        return self.mass_kg * self.gravity_m_s2

    @property
    def hover_thrust_per_rotor_n(self) -> float:
        return self.weight_n / 4.0


class KinematicState(Protocol):
    """What a controller reads: the true state (a :class:`Quadrotor`) or an estimate of it."""

    n_m: float
    e_m: float
    d_m: float
    vn_m_s: float
    ve_m_s: float
    vd_m_s: float
    qw: float
    qx: float
    qy: float
    qz: float
    p_rad_s: float
    q_rad_s: float
    r_rad_s: float


class Mixer:
    """Collective thrust and body torques -> four rotor thrusts (quad X, PX4 numbering)."""

    __slots__ = ("_inv_k", "_inv_s", "_max")

    def __init__(self, params: MamboParams) -> None:
        self._inv_s = 1.0 / (4.0 * params.arm_m * math.sqrt(0.5))  # 1 / (4 * lever arm)
        self._inv_k = 1.0 / (4.0 * params.yaw_torque_per_thrust_m)
        self._max = params.max_thrust_per_rotor_n

    def mix(
        self, thrust_n: float, tau_x: float, tau_y: float, tau_z: float
    ) -> tuple[float, float, float, float]:
        """Rotor thrust commands (N) in [0, max]; roll/pitch keep priority over yaw and thrust."""
        base = thrust_n * 0.25
        inv_s = self._inv_s
        x = tau_x * inv_s
        y = tau_y * inv_s
        z = tau_z * self._inv_k
        top = self._max
        lo = base - x  # the rotors' shared partial sums, left to right as written out
        hi = base + x
        t1 = lo + y + z
        t2 = hi - y + z
        t3 = hi + y - z
        t4 = lo - y - z
        if (
            t1 >= 0.0 and t2 >= 0.0 and t3 >= 0.0 and t4 >= 0.0
            and t1 <= top and t2 <= top and t3 <= top and t4 <= top
        ):  # fmt: skip
            return (t1, t2, t3, t4)  # the common case: nothing saturates
        return self._desaturate(base, x, y, z)

    def _desaturate(
        self, base: float, x: float, y: float, z: float
    ) -> tuple[float, float, float, float]:
        top = self._max
        half = 0.5 * top
        xy = abs(x) + abs(y)
        # Yaw is the weakest axis: shrink it first; then roll/pitch if they alone exceed the range.
        z_room = max(0.0, half - xy)
        z = max(-z_room, min(z_room, z))
        spread = xy + abs(z)
        if spread > half:
            k = half / spread
            x, y, z = x * k, y * k, z * k
            spread = half
        # Keep the differential; move the collective so that every rotor stays in range.
        if base + spread > top:
            base = top - spread
        elif base - spread < 0.0:
            base = spread
        return (
            min(top, max(0.0, base - x + y + z)),
            min(top, max(0.0, base + x - y + z)),
            min(top, max(0.0, base + x + y - z)),
            min(top, max(0.0, base - x - y - z)),
        )


class Quadrotor:
    """The rigid body: fixed-step semi-implicit Euler with exact motor-lag discretisation.

    State attributes (floats, SI): ``n_m, e_m, d_m`` position NED; ``vn_m_s, ve_m_s, vd_m_s``
    velocity NED; ``qw, qx, qy, qz`` attitude body -> NED; ``p_rad_s, q_rad_s, r_rad_s`` body
    rates; ``thrusts_n`` the four rotor thrusts. ``on_ground`` is True while resting on the floor.
    """

    __slots__ = (
        "_c",
        "_dt_cache",
        "_lag_cache",
        "d_m",
        "e_m",
        "n_m",
        "on_ground",
        "p_rad_s",
        "params",
        "q_rad_s",
        "qw",
        "qx",
        "qy",
        "qz",
        "r_rad_s",
        "t1",
        "t2",
        "t3",
        "t4",
        "vd_m_s",
        "ve_m_s",
        "vn_m_s",
    )

    def __init__(
        self,
        params: MamboParams | None = None,
        position_ned_m: Sequence[float] = (0.0, 0.0, 0.0),
        yaw_rad: float = 0.0,
    ) -> None:
        self.params = params if params is not None else MamboParams()
        pr = self.params
        ixx, iyy, izz = pr.inertia_kg_m2
        # Per-step constants, unpacked from this tuple in step(): about 3 % faster per step
        # (1.7 us) than reading them from a slotted frozen dataclass (A/B in one process).
        self._c = (
            pr.max_thrust_per_rotor_n,
            pr.arm_m * math.sqrt(0.5),
            pr.yaw_torque_per_thrust_m,
            1.0 / ixx, 1.0 / iyy, 1.0 / izz,
            izz - iyy, ixx - izz, iyy - ixx,
            pr.angular_drag_n_m_s,
            1.0 / pr.mass_kg,
            pr.drag_n_s_m[0] / pr.mass_kg, pr.drag_n_s_m[1] / pr.mass_kg,
            pr.gravity_m_s2,
            pr.ground_friction,
        )  # fmt: skip
        self.reset(position_ned_m, yaw_rad)
        self._dt_cache = -1.0
        self._lag_cache = 1.0

    def reset(
        self, position_ned_m: Sequence[float] = (0.0, 0.0, 0.0), yaw_rad: float = 0.0
    ) -> None:
        """Place the vehicle at rest, level, with the given yaw; rotors stopped."""
        if len(position_ned_m) != 3 or not all(math.isfinite(v) for v in position_ned_m):
            raise VehicleError(f"position_ned_m must be 3 finite numbers, got {position_ned_m!r}")
        if position_ned_m[2] > 0:
            raise VehicleError(
                f"the floor is down = 0: a start at down = {position_ned_m[2]} is below it; "
                "use down <= 0"
            )
        self.n_m, self.e_m, self.d_m = (float(v) for v in position_ned_m)
        self.vn_m_s = self.ve_m_s = self.vd_m_s = 0.0
        self.qw, self.qx, self.qy, self.qz = quaternion_from_euler(0.0, 0.0, yaw_rad)
        self.p_rad_s = self.q_rad_s = self.r_rad_s = 0.0
        self.t1 = self.t2 = self.t3 = self.t4 = 0.0
        self.on_ground = self.d_m >= 0.0

    @property
    def position_ned_m(self) -> tuple[float, float, float]:
        return (self.n_m, self.e_m, self.d_m)

    @property
    def velocity_ned_m_s(self) -> tuple[float, float, float]:
        return (self.vn_m_s, self.ve_m_s, self.vd_m_s)

    @property
    def quaternion(self) -> tuple[float, float, float, float]:
        """(w, x, y, z), body -> NED."""
        return (self.qw, self.qx, self.qy, self.qz)

    @property
    def body_rates_rad_s(self) -> tuple[float, float, float]:
        return (self.p_rad_s, self.q_rad_s, self.r_rad_s)

    @property
    def thrusts_n(self) -> tuple[float, float, float, float]:
        return (self.t1, self.t2, self.t3, self.t4)

    @property
    def rotor_speeds_rad_s(self) -> tuple[float, float, float, float]:
        """Rotor speeds implied by the thrusts (T = k_f * omega^2)."""
        k = self.params.thrust_per_rad_s2
        return (
            math.sqrt(self.t1 / k),
            math.sqrt(self.t2 / k),
            math.sqrt(self.t3 / k),
            math.sqrt(self.t4 / k),
        )

    def step(self, dt_s: float, motor_commands: Sequence[float]) -> None:
        """Advance ``dt_s`` with rotor thrust commands ``motor_commands`` (4 values, N)."""
        if dt_s != self._dt_cache:
            if not dt_s > 0:
                raise VehicleError(f"dt_s must be > 0, got {dt_s}")
            tau = self.params.motor_time_constant_s
            self._lag_cache = 1.0 - math.exp(-dt_s / tau) if tau > 0 else 1.0
            self._dt_cache = dt_s
        lag = self._lag_cache
        top, lever, km, jx, jy, jz, gx, gy, gz, ca, inv_m, ch, cv, grav, mu = self._c
        c1, c2, c3, c4 = motor_commands
        # Rotor lag (exact for a command held over the step), commands clipped to what rotors give.
        c1 = top if c1 > top else (0.0 if c1 < 0.0 else c1)
        c2 = top if c2 > top else (0.0 if c2 < 0.0 else c2)
        c3 = top if c3 > top else (0.0 if c3 < 0.0 else c3)
        c4 = top if c4 > top else (0.0 if c4 < 0.0 else c4)
        t1 = self.t1 + (c1 - self.t1) * lag
        t2 = self.t2 + (c2 - self.t2) * lag
        t3 = self.t3 + (c3 - self.t3) * lag
        t4 = self.t4 + (c4 - self.t4) * lag
        self.t1, self.t2, self.t3, self.t4 = t1, t2, t3, t4

        # Torques in body FRD (rotor i at (x_i, y_i): tau = r x (0, 0, -T)); Euler's equations.
        tx = lever * (-t1 + t2 + t3 - t4)
        ty = lever * (t1 - t2 + t3 - t4)
        tz = km * (t1 + t2 - t3 - t4)
        p, q, r = self.p_rad_s, self.q_rad_s, self.r_rad_s
        p, q, r = (
            p + dt_s * (tx - gx * q * r - ca * p) * jx,
            q + dt_s * (ty - gy * r * p - ca * q) * jy,
            r + dt_s * (tz - gz * p * q - ca * r) * jz,
        )

        # Attitude: exact rotation by the (new) rate held over the step.
        qw, qx, qy, qz = self.qw, self.qx, self.qy, self.qz
        w2 = p * p + q * q + r * r
        if w2 > 1e-18:
            wn = math.sqrt(w2)
            half = 0.5 * wn * dt_s
            c = math.cos(half)
            k = math.sin(half) / wn
            dx, dy, dz = p * k, q * k, r * k
            qw, qx, qy, qz = (
                qw * c - qx * dx - qy * dy - qz * dz,
                qw * dx + qx * c + qy * dz - qz * dy,
                qw * dy - qx * dz + qy * c + qz * dx,
                qw * dz + qx * dy - qy * dx + qz * c,
            )
            inv = 1.0 / math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
            qw, qx, qy, qz = qw * inv, qx * inv, qy * inv, qz * inv

        # Translation: thrust along body -z (third column of R, negated), gravity, linear drag.
        fz = -(t1 + t2 + t3 + t4) * inv_m
        vn, ve, vd = self.vn_m_s, self.ve_m_s, self.vd_m_s
        an = fz * 2.0 * (qx * qz + qw * qy) - ch * vn
        ae = fz * 2.0 * (qy * qz - qw * qx) - ch * ve
        ad = fz * (1.0 - 2.0 * (qx * qx + qy * qy)) + grav - cv * vd
        vn += an * dt_s
        ve += ae * dt_s
        vd += ad * dt_s
        d = self.d_m + vd * dt_s

        # Floor contact: no penetration; resting (pressed down) means friction and a level body.
        on_ground = False
        if d >= 0.0:
            d = 0.0
            if vd > 0.0:
                vd = 0.0
            if ad >= 0.0:  # net force presses the feet on the floor
                on_ground = True
                vd = 0.0
                dv = mu * ad * dt_s
                vh = math.hypot(vn, ve)
                if vh <= dv:
                    vn = ve = 0.0
                else:
                    f = 1.0 - dv / vh
                    vn *= f
                    ve *= f
                yaw = yaw_from_quaternion(qw, qx, qy, qz)
                qw, qx, qy, qz = math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)
                p = q = r = 0.0

        self.on_ground = on_ground
        self.n_m += vn * dt_s
        self.e_m += ve * dt_s
        self.d_m = d
        self.vn_m_s, self.ve_m_s, self.vd_m_s = vn, ve, vd
        self.qw, self.qx, self.qy, self.qz = qw, qx, qy, qz
        self.p_rad_s, self.q_rad_s, self.r_rad_s = p, q, r
