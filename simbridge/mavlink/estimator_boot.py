"""A slow estimator at boot, as a cold SITL has one (``simbridge serve --ready-delay S``).

For ``delay_s`` seconds after the first message a client sends (as ArduPilot SITL's SERIAL0
waits for its client before it boots), the vehicle has no position estimate: no
LOCAL_POSITION_NED, GLOBAL_POSITION_INT or HOME_POSITION, and the ArduPilot persona's
EKF_STATUS_REPORT shows attitude only, in constant-position mode. Halfway the ArduPilot persona's
EKF sets its origin (GPS_GLOBAL_ORIGIN answers from then on), at ``delay_s`` it starts using GPS;
its STATUSTEXTs are EKF3's own words (docs/mavlink.md, 'Waiting for the estimator'). Pure: the
persona asks with its simulated time.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from pymavlink.dialects.v20 import all as mavlink2

M = mavlink2

# Not sent while there is no position estimate (ArduPilot and PX4 publish none).
NO_ESTIMATE_WITHHOLDS = frozenset({M.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
                                   M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
                                   M.MAVLINK_MSG_ID_HOME_POSITION})
EKF_READY_FLAGS: int = (M.EKF_ATTITUDE | M.EKF_VELOCITY_HORIZ | M.EKF_VELOCITY_VERT
                   | M.EKF_POS_HORIZ_REL | M.EKF_POS_HORIZ_ABS | M.EKF_POS_VERT_ABS
                   | M.EKF_PRED_POS_HORIZ_REL | M.EKF_PRED_POS_HORIZ_ABS)
EKF_BOOT_FLAGS: int = M.EKF_ATTITUDE | M.EKF_CONST_POS_MODE  # aligned, no position yet
ORIGIN_AT = 0.5  # share of the delay after which the EKF sets its origin (ArduPilot SITL: 19 s
# of 41 s, docs/mavlink.md)
# (share of the delay, text) of EKF3 on ArduPilot SITL, in the order it says them
ARDUPILOT_TEXTS = ((0.0, "EKF3 IMU0 initialised"), (0.05, "EKF3 IMU0 tilt alignment complete"),
                   (0.1, "EKF3 IMU0 MAG0 initial yaw alignment complete"),
                   (ORIGIN_AT, "EKF3 IMU0 origin set"), (1.0, "EKF3 IMU0 is using GPS"))


@dataclass
class EstimatorBoot:
    """When the estimate becomes valid; ``delay_s`` 0: at once (the default)."""

    delay_s: float = 0.0
    texts: tuple[tuple[float, str], ...] = ()  # (share of the delay, text) still to say
    _said: int = field(default=0, init=False)
    _start_s: float | None = field(default=None, init=False)

    def __post_init__(self) -> None:
        if not self.delay_s >= 0:
            raise ValueError(f"ready delay {self.delay_s} s must be >= 0")
        if self.delay_s == 0:
            self.texts = ()

    def heard(self, t_s: float) -> None:
        """A client's message at ``t_s``: the first one starts the boot."""
        if self._start_s is None:
            self._start_s = t_s

    def _since(self, share: float, t_s: float) -> bool:
        """``share`` of the delay has passed since the boot started, at ``t_s``."""
        if self.delay_s == 0:
            return True
        return self._start_s is not None and t_s - self._start_s >= share * self.delay_s

    def ready(self, t_s: float) -> bool:
        """The position estimate is valid at ``t_s``."""
        return self._since(1.0, t_s)

    def origin_set(self, t_s: float) -> bool:
        return self._since(ORIGIN_AT, t_s)

    def withholds(self, msg_id: int, t_s: float) -> bool:
        return msg_id in NO_ESTIMATE_WITHHOLDS and not self.ready(t_s)

    def ekf_flags(self, t_s: float) -> int:
        """EKF_STATUS_REPORT.flags at ``t_s``."""
        return EKF_READY_FLAGS if self.ready(t_s) else EKF_BOOT_FLAGS

    def due_texts(self, t_s: float) -> list[str]:
        """The texts due by ``t_s`` not said yet, oldest first."""
        out = []
        while self._said < len(self.texts) and self._since(self.texts[self._said][0], t_s):
            out.append(self.texts[self._said][1])
            self._said += 1
        return out
