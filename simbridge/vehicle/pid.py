"""Three PID axes in PX4's form, stepped together: the cascade's velocity loop (north, east,
down) and its rate loop (roll, pitch, yaw rate) are one :class:`PidAxes` each."""

from __future__ import annotations

PidGains = tuple[float, float, float]  # (P, I, D)


class PidAxes:
    """Three PID axes with one integrator bound: each integrator holds the integral of ``ki e``
    (within +-``i_max``), each derivative acts on the measurement's change over the step.

    The axes are written out side by side in :meth:`step` rather than kept as three scalar
    objects: one call per loop instead of three saves 5 % of a cascade update
    (``redline-bench-controller``).
    """

    __slots__ = (
        "i1", "i2", "i3", "i_max", "i_min", "kd1", "kd2", "kd3", "ki1", "ki2", "ki3", "kp1",
        "kp2", "kp3", "m1", "m2", "m3",
    )  # fmt: skip

    def __init__(self, axis1: PidGains, axis2: PidGains, axis3: PidGains, i_max: float) -> None:
        self.kp1, self.ki1, self.kd1 = axis1
        self.kp2, self.ki2, self.kd2 = axis2
        self.kp3, self.ki3, self.kd3 = axis3
        self.i_min, self.i_max = -i_max, i_max
        self.reset()
        self.hold(0.0, 0.0, 0.0)

    def reset(self) -> None:
        """Empty the integrators."""
        self.i1 = self.i2 = self.i3 = 0.0

    def hold(self, m1: float, m2: float, m3: float) -> None:
        """Take these as the last measurements: the next step sees no change of them."""
        self.m1, self.m2, self.m3 = m1, m2, m3

    def step(
        self, s1: float, s2: float, s3: float, m1: float, m2: float, m3: float, dt_s: float,
        inv_dt: float,
    ) -> tuple[float, float, float]:  # fmt: skip
        """The outputs ``kp e + i - kd d / dt`` for the setpoints ``s`` and the measurements
        ``m`` (``e = s - m``; ``d`` the change of ``m`` since the last step; ``inv_dt = 1 / dt``).
        """
        e1 = s1 - m1
        e2 = s2 - m2
        e3 = s3 - m3
        lo, hi = self.i_min, self.i_max
        i = self.i1 + self.ki1 * e1 * dt_s
        self.i1 = i1 = hi if i > hi else (lo if i < lo else i)
        i = self.i2 + self.ki2 * e2 * dt_s
        self.i2 = i2 = hi if i > hi else (lo if i < lo else i)
        i = self.i3 + self.ki3 * e3 * dt_s
        self.i3 = i3 = hi if i > hi else (lo if i < lo else i)
        u1 = self.kp1 * e1 + i1 - self.kd1 * (m1 - self.m1) * inv_dt
        u2 = self.kp2 * e2 + i2 - self.kd2 * (m2 - self.m2) * inv_dt
        u3 = self.kp3 * e3 + i3 - self.kd3 * (m3 - self.m3) * inv_dt
        self.m1, self.m2, self.m3 = m1, m2, m3
        return u1, u2, u3
