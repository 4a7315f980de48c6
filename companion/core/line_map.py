"""A map of the line ahead: the frame's line pixels chained into a polyline on the floor.

docs/algorithm.md, 'Redline's trajectory'. From the tracker's VTP the chain steps
``step_px`` at a time along the eroded mask: each next point is the centroid of the line
pixels on a ring of that radius around the current point, within ``half_angle_rad`` of the
direction so far (the paper's VTP, repeated). It also steps back from the VTP towards the
vehicle, so the map covers the line under it. The pixels become floor points through the
tracker's camera geometry (:meth:`PathTracker.floor_ne`), so the map stays where the line is
while the vehicle moves between frames.
"""

from __future__ import annotations

import bisect
import itertools
import math

import numpy as np
from numpy.typing import NDArray

from companion.core.angles import wrap_rad
from companion.core.kernel_set import Kernels, compiled
from companion.core.params import TrajectoryParams

Points = NDArray[np.float64]


class LineMap:
    """A polyline on the floor, (north, east) metres, in the direction of travel.

    The planner asks it several questions every 5 ms step about a few dozen vertices: the
    queries run on Python floats, which is faster than numpy at that size.
    """

    def __init__(self, points_ne: Points, kernels: Kernels | None = None) -> None:
        """``kernels``: the set whose nearest_on_polyline projects (default: compiled)."""
        self._kernels = kernels or compiled()
        self.points = np.asarray(points_ne, np.float64).reshape(-1, 2)
        self._pts = [(float(n), float(e)) for n, e in self.points]
        self._seg = [(b[0] - a[0], b[1] - a[1]) for a, b in itertools.pairwise(self._pts)]
        self._seg_len = [math.hypot(dn, de) for dn, de in self._seg]
        arc = [0.0]
        for length in self._seg_len:
            arc.append(arc[-1] + length)
        self._arc = arc
        self.arc_m = np.array(arc)
        self.length_m = arc[-1]
        # worked out once per map, not on every query: what each segment's queries divide by
        self._len_floor = [max(length, 1e-12) for length in self._seg_len]
        self._dir = [(sn / d, se / d) for (sn, se), d in zip(self._seg, self._len_floor,
                                                               strict=True)]
        proj = [(an, ae, sn, se, max(length * length, 1e-12), length, s0)
                for (an, ae), (sn, se), length, s0
                in zip(self._pts, self._seg, self._seg_len, arc, strict=False)]
        self._proj = np.array(proj, np.float64).reshape(-1, 7)  # for nearest_on_polyline

    def project(self, north_m: float, east_m: float) -> float:
        """Arc length of the map's point nearest (north, east) (0 for a one-point map)."""
        # compiled: half the time of the loop in Python (7 segments), the same floats
        return self._kernels.nearest_on_polyline(self._proj, north_m, east_m)

    def point_at(self, s_m: float) -> tuple[float, float]:
        """The map's point at arc length ``s_m`` (clamped to the map)."""
        n, e, _, _ = self.pose_at(s_m)
        return n, e

    def direction_at(self, s_m: float) -> tuple[float, float]:
        """Unit tangent (north, east) at arc length ``s_m``; (0, 0) for a one-point map."""
        _, _, dn, de = self.pose_at(s_m)
        return dn, de

    def pose_at(self, s_m: float) -> tuple[float, float, float, float]:
        """:meth:`point_at` and :meth:`direction_at` at once: (north, east, d_north, d_east)."""
        i, u = self._locate(s_m)
        last = len(self._seg) - 1
        if i > last:  # the map's end: its last point, heading along its last segment
            n, e = self._pts[-1]
            dn, de = self._dir[last] if last >= 0 else (0.0, 0.0)
            return n, e, dn, de
        (an, ae), (sn, se) = self._pts[i], self._seg[i]
        dn, de = self._dir[i]
        return an + u * sn, ae + u * se, dn, de

    def heading_near(self, north_m: float, east_m: float, within_m: float) -> float | None:
        """The map's heading (radians from north) where it passes within ``within_m`` of
        (north, east); None where it does not."""
        if not self._seg:
            return None
        s = self.project(north_m, east_m)
        n, e, dn, de = self.pose_at(s)
        if math.hypot(n - north_m, e - east_m) > within_m:
            return None
        return math.atan2(de, dn)

    def truncated(self, s_m: float) -> LineMap:
        """The map up to arc length ``s_m``."""
        i, _ = self._locate(s_m)
        return LineMap(np.vstack([self.points[: i + 1], [self.point_at(s_m)]]), self._kernels)

    def turn_angles(self, window_m: float) -> Points:
        """At each vertex, the heading change between the map ``window_m`` before and after it
        (radians, >= 0); 0 where the map does not reach that far both ways."""
        out = np.zeros(len(self._pts))
        for i, s in enumerate(self._arc):
            if s - window_m < 0 or s + window_m > self.length_m:
                continue
            (n0, e0), (n1, e1) = self.point_at(s - window_m), self.point_at(s)
            n2, e2 = self.point_at(s + window_m)
            out[i] = abs(wrap_rad(math.atan2(e2 - e1, n2 - n1) - math.atan2(e1 - e0, n1 - n0)))
        return out

    def _locate(self, s_m: float) -> tuple[int, float]:
        """(segment, fraction along it) of arc length ``s_m``, clamped to the map; the
        segment is len(segments) at the map's end."""
        s = 0.0 if s_m < 0.0 else s_m  # min(max(s_m, 0.0), length_m) without the calls
        s = self.length_m if self.length_m < s else s
        i = bisect.bisect_right(self._arc, s) - 1
        if i < 0:
            i = 0
        if i >= len(self._seg):
            return len(self._seg), 0.0
        return i, (s - self._arc[i]) / self._len_floor[i]


class PixelChain:
    """Chains the line pixels of an eroded mask from a start point, ring by ring."""

    def __init__(self, params: TrajectoryParams, width_px: int, height_px: int,
                 kernels: Kernels | None = None) -> None:
        """``kernels``: the set whose ring_sums takes a step (default: compiled)."""
        self.params = params
        self._kernels = kernels or compiled()
        self.width_px, self.height_px = width_px, height_px
        r = params.step_px * width_px / 160
        span = math.ceil(r + 1)
        dr, dc = np.mgrid[-span:span + 1, -span:span + 1]
        dist = np.hypot(dr, dc)
        ring = np.abs(dist - r) <= 1.0
        self._dr, self._dc = dr[ring].astype(np.int64), dc[ring].astype(np.int64)
        self._bearing = np.arctan2(self._dc, -self._dr)  # atan2(e_y, e_x), image up = forward
        self._margin = span
        self._ring_flat = self._dr * width_px + self._dc  # flat offsets, for kernels.ring_sums

    def trace(
        self, mask: NDArray[np.uint8], start_rc: tuple[float, float], bearing_rad: float,
        steps: int,
    ) -> list[tuple[float, float]]:
        """Up to ``steps`` points (row, col) after ``start_rc``, heading ``bearing_rad`` first.

        Stops where the ring would leave the image (the line goes on out of view) or holds
        fewer than ``min_ring_px`` line pixels (the line ends)."""
        p = self.params
        out: list[tuple[float, float]] = []
        row, col, heading = start_rc[0], start_rc[1], bearing_rad
        for _ in range(steps):
            r0, c0 = round(row), round(col)
            m = self._margin
            if not (m <= r0 < self.height_px - m and m <= c0 < self.width_px - m):
                break
            # the line pixels on the ring within half_angle_rad of the heading (compiled: a
            # fifth of the time of numpy's passes over the ring per trace)
            count, rows, cols = self._kernels.ring_sums(
                mask, r0 * self.width_px + c0, self._ring_flat, self._bearing, self._dr,
                self._dc, heading, p.half_angle_rad)
            if count < p.min_ring_px:
                break
            # the mean of whole pixel indices: their exact sum over the count
            row, col = (r0 * count + rows) / count, (c0 * count + cols) / count
            heading = math.atan2(col - c0, r0 - row)
            out.append((row, col))
        return out

    def polyline_rc(
        self, mask: NDArray[np.uint8], vtp_rc: tuple[float, float], bearing_rad: float
    ) -> list[tuple[float, float]]:
        """The line through the VTP in pixels: ``back_steps`` towards the vehicle, the VTP,
        then up to ``ahead_steps`` on along the line."""
        p = self.params
        back = self.trace(mask, vtp_rc, bearing_rad + math.pi, p.back_steps)
        ahead = self.trace(mask, vtp_rc, bearing_rad, p.ahead_steps)
        return [*reversed(back), vtp_rc, *ahead]
