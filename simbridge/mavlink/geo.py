"""The fixed home a simulated vehicle reports, and local NED <-> WGS-84 around it.

The simulator has no globe: it flies in local NED metres from its start. Clients (MAVSDK, QGC)
want a global position too, so the start is pinned to a home location and NED offsets are
turned into latitude and longitude with a flat-earth (equirectangular) map, exact to well under
a millimetre over the few metres of an arena.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

EARTH_RADIUS_M = 6_378_137.0  # WGS-84 equatorial radius


@dataclass(frozen=True)
class Home:
    """Where local NED (0, 0, 0) is on Earth; the default is PX4 SITL's default home."""

    lat_deg: float = 47.397742  # PX4_HOME_LAT default of PX4 SITL (Zurich)
    lon_deg: float = 8.545594  # PX4_HOME_LON default of PX4 SITL
    alt_amsl_m: float = 488.0  # PX4_HOME_ALT default of PX4 SITL

    def __post_init__(self) -> None:
        if not (-90.0 < self.lat_deg < 90.0 and -180.0 <= self.lon_deg <= 180.0):
            raise ValueError(
                f"home ({self.lat_deg}, {self.lon_deg}) is not a latitude in (-90, 90) and a "
                "longitude in [-180, 180] degrees"
            )
        if not math.isfinite(self.alt_amsl_m):
            raise ValueError("home altitude must be finite")

    def to_global(self, north_m: float, east_m: float, down_m: float) -> tuple[float, float, float]:
        """(lat_deg, lon_deg, alt_amsl_m) of a local NED point."""
        lat = self.lat_deg + math.degrees(north_m / EARTH_RADIUS_M)
        lon = self.lon_deg + math.degrees(
            east_m / (EARTH_RADIUS_M * math.cos(math.radians(self.lat_deg)))
        )
        return lat, lon, self.alt_amsl_m - down_m

    def to_local(self, lat_deg: float, lon_deg: float, alt_amsl_m: float
                 ) -> tuple[float, float, float]:
        """(north_m, east_m, down_m) of a global point: the inverse of :meth:`to_global`."""
        north = math.radians(lat_deg - self.lat_deg) * EARTH_RADIUS_M
        east = (math.radians(lon_deg - self.lon_deg)
                * EARTH_RADIUS_M * math.cos(math.radians(self.lat_deg)))
        return north, east, self.alt_amsl_m - alt_amsl_m


def parse_home(text: str) -> Home:
    """``"LAT,LON,ALT"`` (degrees, degrees, metres AMSL) as a :class:`Home`."""
    parts = text.split(",")
    if len(parts) != 3:
        raise ValueError(f"home {text!r} must be LAT,LON,ALT (e.g. 47.397742,8.545594,488)")
    try:
        lat, lon, alt = (float(p) for p in parts)
    except ValueError as exc:
        raise ValueError(f"home {text!r}: {exc}") from exc
    return Home(lat, lon, alt)
