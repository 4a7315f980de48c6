"""What makes a track valid, checked independently of the generator: no strip touches one it
does not join, the marker touches only the last strip, it fits the 4 m arena."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from simbridge.world.track import ARENA_SIZE_M, LINE_WIDTH_M, Track

Point = NDArray[np.float64]


def segment_distance(a: Point, b: Point, c: Point, d: Point) -> float:
    """Exact distance between segments a-b and c-d in the plane (0 when they cross)."""
    def point_segment(p: Point, q0: Point, q1: Point) -> float:
        v = q1 - q0
        vv = float(np.dot(v, v))
        t = float(np.clip(np.dot(p - q0, v) / vv, 0.0, 1.0)) if vv > 0 else 0.0
        return float(np.linalg.norm(p - (q0 + t * v)))

    def side(p: Point, q: Point, r: Point) -> float:
        return float((q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]))

    if side(a, b, c) * side(a, b, d) < 0 and side(c, d, a) * side(c, d, b) < 0:
        return 0.0
    return min(point_segment(a, c, d), point_segment(b, c, d),
               point_segment(c, a, b), point_segment(d, a, b))


def turns_rad(track: Track) -> list[float]:
    """The absolute turn at each joint."""
    return [abs((s1.heading_rad - s0.heading_rad + math.pi) % (2 * math.pi) - math.pi)
            for s0, s1 in zip(track.strips, track.strips[1:], strict=False)]


def check_valid(track: Track, arena_m: float = ARENA_SIZE_M) -> None:
    """Assert that ``track`` is valid (see the module docstring)."""
    ends = [(np.array(s.start), np.array(s.end)) for s in track.strips]
    for i, (a, b) in enumerate(ends):
        for c, d in ends[: max(i - 1, 0)]:  # every earlier strip but the one it joins
            assert segment_distance(a, b, c, d) > LINE_WIDTH_M, track.name
    marker = np.array(track.marker.centre)
    clear = track.marker.diameter_m / 2 + LINE_WIDTH_M / 2
    for c, d in ends[:-1]:
        assert segment_distance(marker, marker, c, d) > clear, track.name
    n0, n1, e0, e1 = track.bounds()
    assert n1 - n0 <= arena_m and e1 - e0 <= arena_m, track.name
