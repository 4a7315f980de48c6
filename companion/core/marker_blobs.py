"""Which blob that survives the tracker's disc erosion is the end marker: its shape and place.

The erosion keeps more than the marker: where two strips meet at a sharp turn they lie closer
than a line's width for a while, and that red wedge survives (at the 170 degree hairpin of
``hairpin_170`` the strips overlap for 0.57 m, a wedge as wide as the marker). Size alone
cannot tell them apart; shape can (docs/algorithm.md, "The marker's shape"):

- a disc leaves a round survivor (principal axes about equal); a wedge, a corner's stub or a
  line cut by the image edge leaves an elongated one;
- the survivor of the 0.20 m disc has a known size at a known height: the disc's diameter in
  pixels less what the two erosions take off;
- the marker lies at the end of the line being followed: a red disc elsewhere on the floor (a
  distractor beside the track) is farther from where the line was last seen.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from companion.core.params import TrackingParams


@dataclass(frozen=True, slots=True)
class Blob:
    """One survivor: centroid (row, col), pixel count, equivalent diameter and elongation."""

    rc: tuple[float, float]
    area_px: int
    diameter_px: float  # of the disc with the same area
    elongation: float  # sqrt of the ratio of the principal second moments (1: round)


def blobs(survivors: NDArray[np.uint8], min_px: int) -> list[Blob]:
    """The 8-connected blobs of at least ``min_px`` pixels, with their shapes, in OpenCV's
    label order.

    Labelled within the survivors' bounding box, from an even row and column: 25 times faster
    than over the whole frame, and the same blobs in the same order, as OpenCV's labelling
    scans 2 x 2 blocks and numbers each blob by its first block. A centroid is OpenCV's, the
    exact integer sums over the area, from the blob's moments and its place in the frame.
    """
    left, top, width, height = cv2.boundingRect(survivors)
    if not width:  # nothing survived
        return []
    x0, y0 = left & ~1, top & ~1
    n, labels, stats, _ = cv2.connectedComponentsWithStats(
        survivors[y0 : top + height, x0 : left + width], connectivity=8)
    found = []
    for k in range(1, n):
        area = int(stats[k, cv2.CC_STAT_AREA])
        if area < min_px:
            continue
        x, y, w, h = (int(stats[k, i]) for i in range(4))
        m = cv2.moments((labels[y : y + h, x : x + w] == k).astype(np.uint8), binaryImage=True)
        a, b, c = m["mu20"] / area, m["mu11"] / area, m["mu02"] / area
        root = math.sqrt(((a - c) / 2) ** 2 + b * b)
        major, minor = (a + c) / 2 + root, (a + c) / 2 - root
        elongation = math.sqrt(major / max(minor, 1e-9))
        sum_rows = m["m01"] + (y0 + y) * area  # whole numbers: exact in a float
        sum_cols = m["m10"] + (x0 + x) * area
        found.append(Blob((sum_rows / area, sum_cols / area), area,
                          2 * math.sqrt(area / math.pi), elongation))
    return found


def expected_diameter_px(params: TrackingParams, m_per_px: float, eroded_px: float) -> float:
    """The marker's survivor diameter: the disc in pixels less ``eroded_px`` (both erosions)."""
    return params.marker_diameter_m / m_per_px - eroded_px


def is_marker_shaped(blob: Blob, params: TrackingParams, expected_px: float) -> bool:
    """Round, and as big as the marker's survivor at this height (within the tolerance)."""
    low, high = params.marker_size_ratio
    return (blob.elongation <= params.marker_elongation_max
            and low * expected_px <= blob.diameter_px <= high * expected_px)
