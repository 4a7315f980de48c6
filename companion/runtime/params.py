"""The real-time mission's timing: :class:`RuntimeParams`."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class RuntimeParams:
    """Timing of a real-time mission."""

    takeoff_altitude_m: float = 1.1  # z_H of the authors' model (camera 1 m above the floor)
    setpoint_rate_hz: float = 50.0  # >= 20 Hz (MAVSDK streams 20 Hz; PX4 needs > 2 Hz)
    offboard_prestream_s: float = 1.2  # PX4 wants > 1 s of setpoints before OFFBOARD
    takeoff_done_margin_m: float = 0.1  # take-off counts as done within this of its altitude
    connect_timeout_s: float = 10.0  # ours
    ready_timeout_s: float = 90.0  # position estimate, attitude, home: a cold ArduPilot SITL
    # publishes LOCAL_POSITION_NED 41-42 s after boot (docs/mavlink.md); ours
    camera_timeout_s: float = 5.0  # discovery, and the first frame; ours
    takeoff_timeout_s: float = 20.0  # ours; a 1.1 m climb takes a few seconds
    telemetry_timeout_s: float = 0.5  # no position for this long: hold where it was; ours
    telemetry_lost_s: float = 2.0  # ... and this long: the link is lost, land; ours (a radio
    # gap of a second is common; PX4 waits COM_OF_LOSS_T = 1 s for setpoints)
    land_timeout_s: float = 30.0  # from the land command to disarmed; ours
    land_refused_give_up_s: float = 10.0  # a refused land is asked again every 2 s this long,
    # holding meanwhile; then the vehicle is left holding under the autopilot (ours)
    disarm_after_landed_s: float = 1.0  # on the ground this long: disarm (ArduPilot waits 10 s)
    max_time_s: float = 300.0  # take-off to landing; ours
    on_interrupt: str = "land"  # Ctrl-C: "land" or "hold"
    precision_landing: bool = False  # the marker as LANDING_TARGET once found; centred, the
    # descent to the autopilot's precision landing (docs/mavlink.md, "Precision landing")
    precision_drift_m: float = 0.3  # ... farther than this from the marker: the autopilot's
    # hold stops it (ours)

    def __post_init__(self) -> None:
        if not 0.3 <= self.takeoff_altitude_m <= 10.0:
            raise ValueError(f"take-off altitude {self.takeoff_altitude_m} m not in 0.3..10")
        if not 1.0 <= self.setpoint_rate_hz <= 200.0:
            raise ValueError(f"setpoint rate {self.setpoint_rate_hz} Hz not in 1..200")
        if self.on_interrupt not in ("land", "hold"):
            raise ValueError(f"on_interrupt must be 'land' or 'hold', not {self.on_interrupt!r}")
        if min(self.connect_timeout_s, self.ready_timeout_s, self.camera_timeout_s,
               self.takeoff_timeout_s, self.telemetry_timeout_s, self.land_timeout_s,
               self.land_refused_give_up_s, self.max_time_s, self.precision_drift_m) <= 0:
            raise ValueError("timeouts must be > 0")
        if self.telemetry_lost_s < self.telemetry_timeout_s:
            raise ValueError("telemetry_lost_s must be >= telemetry_timeout_s")
