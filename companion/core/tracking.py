"""Redline's tracker: the paper's VTP and marker, made to survive hairpins and busy views.

Two weaknesses of Algorithm 2 show on random tracks (see the README's random-track figures):
- at a turn sharper than the search sector (about 115 degrees for Theta = 2.3 rad) the VTP is
  lost, and the strip the vehicle came along pulls a wider sector backwards;
- the marker is the centroid of everything that survives the disc erosion, so the blob where two
  strips meet at a sharp corner passes for a marker, or drags the marker's centroid off centre.

The tracker keeps the paper's annulus but remembers where the vehicle has flown: line pixels
that lie on the floor already flown over are not candidates, so the sector can be wide (the
strip behind is never taken for the way on). The VTP is one arc of candidates, the one nearest
the previous bearing. The marker is one surviving blob, round, of the marker's size and near
where the line was last seen (:mod:`companion.core.marker_blobs`), and the vehicle is flown onto
its floor position. With no candidate in the annulus and no marker, the VTP points toward the
nearest line in view not flown yet (docs/algorithm.md, "Redline's tracker"). The tracker needs
the camera's geometry (pixel -> floor metres) and the vehicle's attitude (the camera tilts with
the body), which the paper's algorithm does not.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import NDArray

from companion.core.angles import wrap_rad
from companion.core.disc_erosion import DiscErosion, kernel_rows
from companion.core.ips import ImageProcessor, IpsResult
from companion.core.kernel_set import Kernels
from companion.core.marker_blobs import blobs, expected_diameter_px, is_marker_shaped
from companion.core.params import CameraGeometry, TrackingParams
from companion.core.types import Telemetry


def rotation_body_to_ned(roll_rad: float, pitch_rad: float, yaw_rad: float) -> NDArray[np.float64]:
    """3x3 rotation of body (forward, right, down) vectors into NED (Z-Y-X Euler angles)."""
    cr, sr = math.cos(roll_rad), math.sin(roll_rad)
    cp, sp = math.cos(pitch_rad), math.sin(pitch_rad)
    cy, sy = math.cos(yaw_rad), math.sin(yaw_rad)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


class FlownPath:
    """The vehicle's own ground track, sampled every ``spacing_m``: the newest ``max_points``
    samples, in a ring buffer (a search costs one vectorised pass, whatever the flight's length).
    """

    def __init__(self, spacing_m: float, max_points: int, kernels: Kernels) -> None:
        self._spacing_m = spacing_m
        self._kernels = kernels
        self._points = np.empty((max_points, 2))
        self._count = 0  # samples stored, up to max_points
        self._next = 0  # where the next sample goes (over the oldest once full)
        self._last: tuple[float, float] | None = None

    def add(self, north_m: float, east_m: float) -> None:
        last = self._last  # hypot of the difference is math.dist, without building a tuple
        if last is None or math.hypot(last[0] - north_m, last[1] - east_m) >= self._spacing_m:
            self._points[self._next] = north_m, east_m
            self._next = (self._next + 1) % len(self._points)
            self._count = min(self._count + 1, len(self._points))
            self._last = (north_m, east_m)

    def near(self, north_m: float, east_m: float, radius_m: float) -> NDArray[np.float64]:
        """(N, 2) samples within ``radius_m`` of a position, in no particular order."""
        return self._kernels.rows_within(self._points[: self._count], north_m, east_m,
                                   radius_m * radius_m)  # compiled: the same floats


class PathTracker:
    """Re-derives the VTP and the marker of an :class:`IpsResult` with the flown path in mind."""

    def __init__(self, params: TrackingParams, camera: CameraGeometry, ips: ImageProcessor) -> None:
        """Searches the same annulus as ``ips``, the processor whose results it refines."""
        self.params = params
        self.camera = camera
        width_px, height_px = ips.width_px, ips.height_px
        self.focal_px = camera.focal_px(width_px, height_px)
        self.centre_rc = rc, cc = ips.centre_rc
        rows, cols = np.mgrid[0:height_px, 0:width_px]
        r = np.hypot(rows - rc, cols - cc)
        ring = (r >= ips.r_min_px) & (r <= ips.r_max_px)
        self._r_max_px = ips.r_max_px
        flat = np.flatnonzero(ring)
        fwd, right = rc - rows.ravel()[flat], cols.ravel()[flat] - cc
        order = np.argsort(np.arctan2(right, fwd), kind="stable")  # by bearing: runs are arcs
        self._flat = flat[order]
        self._fwd_px = fwd[order].astype(np.float64)  # e_x of each pixel
        self._right_px = right[order].astype(np.float64)  # e_y
        self._bearing = np.arctan2(self._right_px, self._fwd_px)
        radius = max(1, round(params.marker_erosion_px * width_px / 160))
        ellipse = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1))
        self._kernels = ips.kernels
        self._disc = DiscErosion(kernel_rows(np.asarray(ellipse, np.uint8)), height_px, width_px,
                                 self._kernels)
        square = round(ips.params.erosion_px * width_px / ips.params.reference_width_px)
        self._eroded_px = max(square - 1, 0) + 2 * radius  # what both erosions take off a disc
        self._prev_bearing: float | None = None
        # where the line was last seen, the VTP's or the marker's (e_x, e_y) with its telemetry:
        # put on the floor only when a marker is looked for
        self._line_seen: tuple[Telemetry, float, float] | None = None
        self.beyond = False  # the latest VTP lies toward a line outside the annulus
        self.path = FlownPath(params.path_spacing_m, params.path_points, self._kernels)

    def reset(self) -> None:
        self._prev_bearing = None
        self._line_seen = None

    def remember(self, telemetry: Telemetry) -> None:
        """Feed the vehicle's position (every planner step)."""
        n, e, _ = telemetry.position_ned_m
        self.path.add(n, e)

    def m_per_px(self, telemetry: Telemetry) -> float:
        """Floor metres per pixel near the image centre at the vehicle's height."""
        return self.m_per_px_at(telemetry.height_m)

    def m_per_px_at(self, height_m: float) -> float:
        """Floor metres per pixel near the image centre at body height ``height_m``."""
        return max(height_m - self.camera.below_body_m, 0.05) / self.focal_px

    def floor_ne(
        self, telemetry: Telemetry, fwd_px: NDArray[np.float64], right_px: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(north, east) where the camera rays of image errors (e_x, e_y) meet the floor.

        The camera is fixed to the body: its rays turn with the attitude (roll, pitch, yaw).
        """
        rot = rotation_body_to_ned(telemetry.roll_rad, telemetry.pitch_rad, telemetry.yaw_rad)
        f = self.focal_px
        body = np.empty((3, len(fwd_px)))  # the rays in the body frame, one per column
        np.divide(fwd_px, f, out=body[0])
        np.divide(right_px, f, out=body[1])
        body[2] = 1.0
        rays = rot @ body
        # the camera, below the body along its z axis: in floats (most calls map one pixel)
        (_, _, zn), (_, _, ze), (_, _, zd) = rot.tolist()
        north, east, down = telemetry.position_ned_m
        below = self.camera.below_body_m
        cam_n, cam_e, cam_d = north + zn * below, east + ze * below, down + zd * below
        t = max(-cam_d, 0.05) / np.maximum(rays[2], 0.1)  # along each ray to the floor
        return cam_n + t * rays[0], cam_e + t * rays[1]

    def marker_ne(self, result: IpsResult, telemetry: Telemetry) -> tuple[float, float] | None:
        """The marker's floor position (north, east), tilt included; None without a marker."""
        if not result.flag_marker:
            return None
        north, east = self.floor_ne(telemetry, *(np.array([e]) for e in result.marker_error_px))
        return float(north[0]), float(east[0])

    def level_error_px(
        self, telemetry: Telemetry, north_m: float, east_m: float, height_m: float | None = None
    ) -> tuple[float, float]:
        """(e_x, e_y) a level camera would see a floor point with, at the vehicle's position
        and ``height_m`` (None: the vehicle's height)."""
        k = self.m_per_px_at(telemetry.height_m if height_m is None else height_m)
        c, s = math.cos(telemetry.yaw_rad), math.sin(telemetry.yaw_rad)
        dn, de = north_m - telemetry.position_ned_m[0], east_m - telemetry.position_ned_m[1]
        return (c * dn + s * de) / k, (-s * dn + c * de) / k

    def refine(self, result: IpsResult, telemetry: Telemetry, searching: bool) -> IpsResult:
        """The result with the tracker's VTP (and, when ``searching``, its marker)."""
        p = self.params
        # the candidates, by bearing: the annulus' line pixels, each test on those left only
        idx = np.flatnonzero(result.mask.ravel().take(self._flat))
        centre = self._prev_bearing
        if centre is not None:
            idx = idx[np.abs(wrap_rad(self._bearing[idx] - centre)) <= p.sector_rad / 2]
        n0, e0, _ = telemetry.position_ned_m
        flown = self.path.near(n0, e0, self._r_max_px * self.m_per_px(telemetry) + p.flown_width_m)
        if len(idx) and len(flown):
            north, east = self.floor_ne(telemetry, self._fwd_px[idx], self._right_px[idx])
            idx = idx[self._fresh(north, east, flown)]
        arc = self._arc(idx, centre)
        count = len(arc)
        marker_rc, marker_error, marker_px = None, (0.0, 0.0), 0
        if searching:
            marker_rc, marker_px = self._marker(result.mask, telemetry)
            if marker_rc is not None:
                rc, cc = self.centre_rc
                marker_error = (rc - marker_rc[0], marker_rc[1] - cc)
        vtp: tuple[float, float] | None = None
        if count:
            vtp = float(self._fwd_px[arc].mean()), float(self._right_px[arc].mean())
            self._line_seen = (telemetry, *vtp)
        elif marker_rc is None:
            vtp, count = self._beyond(result.mask, telemetry)
        self.beyond = vtp is not None and not len(arc)
        vtp_rc = bearing = None
        error = (0.0, 0.0)
        if vtp is not None:
            error = vtp
            rc, cc = self.centre_rc
            vtp_rc = (rc - vtp[0], cc + vtp[1])
            bearing = math.atan2(vtp[1], vtp[0])
            # the next sector: around this arc; after a VTP from beyond, the whole annulus
            self._prev_bearing = None if self.beyond else bearing
        return IpsResult(
            flag_vtp=count > 0,
            vtp_rc=vtp_rc,
            error_px=error,
            bearing_rad=bearing,
            sector=(centre, p.sector_rad),
            flag_marker=marker_rc is not None,
            marker_rc=marker_rc,
            marker_error_px=marker_error,
            mask=result.mask,
            centre_rc=result.centre_rc,
            annulus_px=result.annulus_px,
            path_pixels=count,
            marker_pixels=marker_px,
            marker_checked=searching,
        )

    def _fresh(self, north: NDArray[np.float64], east: NDArray[np.float64],
               flown: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Which floor points lie farther than ``flown_width_m`` from every flown sample."""
        # compiled, without the (points x samples) matrix of squared distances: the same floats
        return self._kernels.far_from_all(north, east, flown, self.params.flown_width_m**2)

    def _arc(self, idx: NDArray[np.intp], centre: float | None) -> NDArray[np.intp]:
        """The one arc of the annulus that is the way on, of the candidate pixels ``idx``.

        Candidates split into arcs where their bearings leave a gap (``arc_gap_rad``): the line
        ahead, a corner's stub behind, a red object beside the track. The VTP is one of them,
        the arc nearest the previous bearing (the largest on the first frame), never the mean
        of all: the mean of two arcs lies on neither.
        """
        if len(idx) == 0:
            return idx
        b = self._bearing[idx]
        labels = np.concatenate(([0], np.cumsum(np.diff(b) > self.params.arc_gap_rad)))
        last = int(labels[-1])
        if last and b[0] + 2 * math.pi - b[-1] <= self.params.arc_gap_rad:
            labels[labels == last] = 0  # the arc across +-pi is one
            last -= 1
        if not last:
            return idx
        counts = np.bincount(labels)
        if centre is None:
            chosen: NDArray[np.intp] = idx[labels == int(np.argmax(counts))]
            return chosen
        ex = np.bincount(labels, self._fwd_px[idx]) / np.maximum(counts, 1)
        ey = np.bincount(labels, self._right_px[idx]) / np.maximum(counts, 1)
        off = np.abs(wrap_rad(np.arctan2(ey, ex) - centre))
        off[counts == 0] = np.inf
        chosen = idx[labels == int(np.argmin(off))]
        return chosen

    def _beyond(self, mask: NDArray[np.uint8], telemetry: Telemetry,
                ) -> tuple[tuple[float, float] | None, int]:
        """A VTP toward the nearest line not flown yet, when the annulus holds none: the line
        starts outside the annulus (behind the take-off point), or goes on past a hairpin's apex
        where its first stretch lies within ``flown_width_m`` of the strip flown in on.

        Line pixels of the whole view (every ``beyond_step_px``-th row and column) are put on
        the floor; those off the flown path, if at least ``beyond_min_px``, make a VTP in the
        direction of the nearest, at the annulus' radius (the following speed) or nearer.
        Returns (e_x, e_y) and the count, or (None, 0).
        """
        p = self.params
        step = p.beyond_step_px
        rows, cols = np.nonzero(mask[::step, ::step])
        if len(rows) < p.beyond_min_px:
            return None, 0
        rc, cc = self.centre_rc
        fwd, right = (rc - rows * step).astype(np.float64), (cols * step - cc).astype(np.float64)
        north, east = self.floor_ne(telemetry, fwd, right)
        n0, e0, _ = telemetry.position_ned_m
        reach = float(np.max(np.hypot(north - n0, east - e0)))
        flown = self.path.near(n0, e0, reach + p.flown_width_m)
        if len(flown):
            fresh = self._fresh(north, east, flown)
            north, east = north[fresh], east[fresh]
        if len(north) < p.beyond_min_px:
            return None, 0
        d2 = (north - n0) ** 2 + (east - e0) ** 2
        k = int(np.argmin(d2))
        ex, ey = self.level_error_px(telemetry, float(north[k]), float(east[k]))
        scale = min(1.0, self._r_max_px / max(math.hypot(ex, ey), 1e-9))
        return (ex * scale, ey * scale), len(north)

    def _floor_point(self, telemetry: Telemetry, fwd_px: float, right_px: float,
                     ) -> tuple[float, float]:
        north, east = self.floor_ne(telemetry, np.array([fwd_px]), np.array([right_px]))
        return float(north[0]), float(east[0])

    def _marker(self, mask: NDArray[np.uint8], telemetry: Telemetry,
                ) -> tuple[tuple[float, float] | None, int]:
        """Centroid of the marker among the blobs that survive the disc erosion, and its size.

        The marker is a round blob of the marker's size (:mod:`companion.core.marker_blobs`),
        the one nearest where the line was last seen and within ``marker_gate_m`` of it (with
        no line seen yet, the largest). Outside the image counts as floor: a line cut by the
        image edge must not survive as a half-disc (MATLAB's border, which
        :class:`DiscErosion` follows, would keep it), so nothing within the disc's radius of
        the edge survives.
        """
        survivors, (count, _, _) = self._disc.erode(mask)
        if not count:  # the usual case while following: no blob at all
            return None, 0
        r = self._disc.radius_px
        survivors[:r], survivors[-r:], survivors[:, :r], survivors[:, -r:] = 0, 0, 0, 0
        p = self.params
        expected = expected_diameter_px(p, self.m_per_px(telemetry), self._eroded_px)
        round_ones = [b for b in blobs(survivors, p.marker_min_px)
                      if is_marker_shaped(b, p, expected)]
        if not round_ones:
            return None, 0
        best = max(round_ones, key=lambda b: b.area_px)
        if self._line_seen is not None:
            line_ne = self._floor_point(*self._line_seen)
            rc, cc = self.centre_rc
            errors = [(rc - b.rc[0], b.rc[1] - cc) for b in round_ones]
            dist = [math.dist(self._floor_point(telemetry, *e), line_ne) for e in errors]
            k = int(np.argmin(dist))
            if dist[k] > p.marker_gate_m:
                return None, 0
            best = round_ones[k]
            self._line_seen = (telemetry, *errors[k])  # the marker: where to look next
        return best.rc, best.area_px
