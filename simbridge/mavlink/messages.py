"""Telemetry messages built from an autopilot snapshot: pure functions, no I/O; and the
:data:`Message` and :data:`Reply` types every MAVLink module uses.

Units follow the MAVLink definitions: ``time_boot_ms`` is simulated time since start; angles in
rad; GLOBAL_POSITION_INT in degE7, mm and cm/s; headings in cdeg (0..35999).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TypeAlias

from pymavlink.dialects.v20 import all as mav

from simbridge.autopilot.telemetry import VehicleTelemetry
from simbridge.mavlink.geo import Home

Message: TypeAlias = mav.MAVLink_message  # Any to mypy: pymavlink ships no types
Reply = Callable[[Message], None]  # sends a message back to whoever asked

# SYS_STATUS sensor bits a healthy simulated vehicle reports present, enabled and healthy
# (ArduCopter's MAVLINK_SENSOR_PRESENT_DEFAULT plus GPS, which MAVSDK reads as "global position
# ok"); PREARM_CHECK is added to "health" while the vehicle is armable (MAVSDK is_armable).
SENSORS = (
    mav.MAV_SYS_STATUS_SENSOR_3D_GYRO
    | mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | mav.MAV_SYS_STATUS_SENSOR_3D_MAG
    | mav.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    | mav.MAV_SYS_STATUS_SENSOR_GPS
    | mav.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
    | mav.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
    | mav.MAV_SYS_STATUS_SENSOR_YAW_POSITION
    | mav.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
    | mav.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
    | mav.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    | mav.MAV_SYS_STATUS_AHRS
)
BATTERY_VOLTAGE_MV = 3_800  # the Mambo's 1S LiPo, nominal; the simulation never drains it
BATTERY_REMAINING_PCT = 100
# the low-battery fault: below PX4's critical level (BAT_CRIT_THR 7 %), a 1S cell near empty
LOW_BATTERY_VOLTAGE_MV, LOW_BATTERY_REMAINING_PCT = 3_450, 6


def time_boot_ms(t_s: float) -> int:
    return max(0, int(t_s * 1000.0)) & 0xFFFFFFFF


def time_usec(t_s: float) -> int:
    return max(0, int(t_s * 1e6))


def _cdeg(yaw_rad: float) -> int:
    return round(math.degrees(yaw_rad) * 100.0) % 36000


def attitude(tel: VehicleTelemetry) -> mav.MAVLink_attitude_message:
    p, q, r = tel.body_rates_rad_s
    return mav.MAVLink_attitude_message(
        time_boot_ms(tel.t_s), tel.roll_rad, tel.pitch_rad, tel.yaw_rad, p, q, r
    )


def attitude_quaternion(tel: VehicleTelemetry) -> mav.MAVLink_attitude_quaternion_message:
    w, x, y, z = tel.quaternion
    p, q, r = tel.body_rates_rad_s
    return mav.MAVLink_attitude_quaternion_message(
        time_boot_ms(tel.t_s), w, x, y, z, p, q, r, (0.0, 0.0, 0.0, 0.0)
    )


def local_position_ned(tel: VehicleTelemetry) -> mav.MAVLink_local_position_ned_message:
    n, e, d = tel.position_ned_m
    vn, ve, vd = tel.velocity_ned_m_s
    return mav.MAVLink_local_position_ned_message(time_boot_ms(tel.t_s), n, e, d, vn, ve, vd)


def global_position_int(
    tel: VehicleTelemetry, home: Home
) -> mav.MAVLink_global_position_int_message:
    n, e, d = tel.position_ned_m
    vn, ve, vd = tel.velocity_ned_m_s
    lat, lon, alt = home.to_global(n, e, d)
    return mav.MAVLink_global_position_int_message(
        time_boot_ms(tel.t_s),
        round(lat * 1e7),
        round(lon * 1e7),
        round(alt * 1000.0),
        round(-d * 1000.0),
        _clamp16(vn * 100.0),
        _clamp16(ve * 100.0),
        _clamp16(vd * 100.0),
        _cdeg(tel.yaw_rad),
    )


def gps_raw_int(tel: VehicleTelemetry, home: Home) -> mav.MAVLink_gps_raw_int_message:
    n, e, d = tel.position_ned_m
    vn, ve, _ = tel.velocity_ned_m_s
    lat, lon, alt = home.to_global(n, e, d)
    speed = math.hypot(vn, ve)
    cog = _cdeg(math.atan2(ve, vn)) if speed > 0.05 else 65535
    return mav.MAVLink_gps_raw_int_message(
        time_usec(tel.t_s),
        mav.GPS_FIX_TYPE_3D_FIX,
        round(lat * 1e7),
        round(lon * 1e7),
        round(alt * 1000.0),
        80,  # eph: HDOP 0.8 (a good simulated fix)
        120,  # epv: VDOP 1.2
        round(speed * 100.0),
        cog,
        12,  # satellites visible
    )


def vfr_hud(tel: VehicleTelemetry, home: Home) -> mav.MAVLink_vfr_hud_message:
    vn, ve, vd = tel.velocity_ned_m_s
    speed = math.hypot(vn, ve)
    throttle = 0 if not tel.armed or tel.landed_state.value == 1 else 50
    return mav.MAVLink_vfr_hud_message(
        speed,
        speed,
        _cdeg(tel.yaw_rad) // 100,
        throttle,
        home.alt_amsl_m - tel.position_ned_m[2],
        -vd,
    )


def extended_sys_state(tel: VehicleTelemetry) -> mav.MAVLink_extended_sys_state_message:
    return mav.MAVLink_extended_sys_state_message(
        mav.MAV_VTOL_STATE_UNDEFINED, int(tel.landed_state.value)
    )


def _battery(low: bool) -> tuple[int, int]:
    """(voltage in mV, remaining %)."""
    if low:
        return LOW_BATTERY_VOLTAGE_MV, LOW_BATTERY_REMAINING_PCT
    return BATTERY_VOLTAGE_MV, BATTERY_REMAINING_PCT


def sys_status(armable: bool, battery_low: bool = False) -> mav.MAVLink_sys_status_message:
    health = SENSORS | (mav.MAV_SYS_STATUS_PREARM_CHECK if armable else 0)
    voltage_mv, remaining_pct = _battery(battery_low)
    return mav.MAVLink_sys_status_message(
        SENSORS | mav.MAV_SYS_STATUS_PREARM_CHECK,
        SENSORS | mav.MAV_SYS_STATUS_PREARM_CHECK,
        health,
        200,  # load 20 %
        voltage_mv,
        -1,  # current: not measured
        remaining_pct,
        0, 0, 0, 0, 0, 0,
    )


def battery_status(low: bool = False) -> mav.MAVLink_battery_status_message:
    voltage_mv, remaining_pct = _battery(low)
    voltages = [voltage_mv] + [65535] * 9  # one cell, the rest unused
    return mav.MAVLink_battery_status_message(
        0,
        mav.MAV_BATTERY_FUNCTION_ALL,
        mav.MAV_BATTERY_TYPE_LIPO,
        32767,  # temperature unknown
        voltages,
        -1,
        -1,
        -1,
        remaining_pct,
        charge_state=(mav.MAV_BATTERY_CHARGE_STATE_CRITICAL if low
                      else mav.MAV_BATTERY_CHARGE_STATE_OK),
    )


def system_time(t_s: float, unix_time_s: float) -> mav.MAVLink_system_time_message:
    return mav.MAVLink_system_time_message(int(unix_time_s * 1e6), time_boot_ms(t_s))


def home_position(home: Home, t_s: float) -> mav.MAVLink_home_position_message:
    return mav.MAVLink_home_position_message(
        round(home.lat_deg * 1e7),
        round(home.lon_deg * 1e7),
        round(home.alt_amsl_m * 1000.0),
        0.0, 0.0, 0.0,
        (1.0, 0.0, 0.0, 0.0),
        0.0, 0.0, 0.0,
        time_usec(t_s),
    )


def hil_state_quaternion(truth: VehicleTelemetry, home: Home
                         ) -> mav.MAVLink_hil_state_quaternion_message:
    """The true state as PX4 SIH streams it (lat/lon degE7, alt mm AMSL, velocity cm/s)."""
    lat, lon, alt = home.to_global(*truth.position_ned_m)
    vn, ve, vd = truth.velocity_ned_m_s
    return mav.MAVLink_hil_state_quaternion_message(
        time_usec(truth.t_s), truth.quaternion, *truth.body_rates_rad_s, round(lat * 1e7),
        round(lon * 1e7), round(alt * 1000.0), _clamp16(vn * 100.0), _clamp16(ve * 100.0),
        _clamp16(vd * 100.0), 0, 0, 0, 0, 0)


def sim_state(truth: VehicleTelemetry, home: Home) -> mav.MAVLink_sim_state_message:
    """The true state as ArduPilot SITL streams it (lat/lon in degrees and degE7, alt m AMSL)."""
    lat, lon, alt = home.to_global(*truth.position_ned_m)
    return mav.MAVLink_sim_state_message(
        *truth.quaternion, truth.roll_rad, truth.pitch_rad, truth.yaw_rad, 0.0, 0.0, 0.0,
        *truth.body_rates_rad_s, lat, lon, alt, 0.0, 0.0, *truth.velocity_ned_m_s,
        round(lat * 1e7), round(lon * 1e7))


def ekf_status_report(flags: int) -> mav.MAVLink_ekf_status_report_message:
    """ArduPilot's EKF_STATUS_REPORT with ``flags`` (EKF_STATUS_FLAGS) and small variances."""
    return mav.MAVLink_ekf_status_report_message(flags, 0.01, 0.01, 0.01, 0.01, 0.0)


def gps_global_origin(home: Home, t_s: float) -> mav.MAVLink_gps_global_origin_message:
    """The EKF origin: local (0, 0, 0) is at ``home`` (degE7, mm AMSL)."""
    return mav.MAVLink_gps_global_origin_message(
        round(home.lat_deg * 1e7), round(home.lon_deg * 1e7), round(home.alt_amsl_m * 1000.0),
        time_usec(t_s))


def position_target_local_ned(
    t_s: float, target_ned_m: tuple[float, float, float], yaw_rad: float,
    velocity_ned_m_s: tuple[float, float, float] | None = None,
) -> mav.MAVLink_position_target_local_ned_message:
    """The target flown: position + yaw (0x09F8), or with its feed-forward velocity (0x09C0)."""
    n, e, d = target_ned_m
    mask, (vn, ve, vd) = (0x09F8, (0.0, 0.0, 0.0)) if velocity_ned_m_s is None else (
        0x09C0, velocity_ned_m_s)
    return mav.MAVLink_position_target_local_ned_message(
        time_boot_ms(t_s), mav.MAV_FRAME_LOCAL_NED, mask, n, e, d,
        vn, ve, vd, 0.0, 0.0, 0.0, yaw_rad, 0.0,
    )


def autopilot_version(
    capabilities: int, version: tuple[int, int, int], sysid: int
) -> mav.MAVLink_autopilot_version_message:
    """AUTOPILOT_VERSION of an official release ``version`` (major, minor, patch); the uid is
    "SIMB" + sysid (stable, unique enough)."""
    major, minor, patch = version
    sw = (major << 24) | (minor << 16) | (patch << 8) | mav.FIRMWARE_VERSION_TYPE_OFFICIAL
    return mav.MAVLink_autopilot_version_message(
        capabilities, sw, 0, 0, 0, list(b"simbrdg\x00"), [0] * 8, [0] * 8, 0, 0,
        0x5349_4D42_0000_0000 | sysid,
    )  # fmt: skip


def statustext_chunks(
    severity: int, text: str, text_id: int
) -> list[mav.MAVLink_statustext_message]:
    """One STATUSTEXT, or several chunks sharing ``text_id`` when longer than 50 characters."""
    raw = text.encode("ascii", errors="replace")
    if len(raw) <= 50:
        return [mav.MAVLink_statustext_message(severity, raw, 0, 0)]
    chunks = [raw[i : i + 50] for i in range(0, len(raw), 50)]
    return [mav.MAVLink_statustext_message(severity, c, text_id, k) for k, c in enumerate(chunks)]


def _clamp16(v: float) -> int:
    return max(-32768, min(32767, round(v)))
