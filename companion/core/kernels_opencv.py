"""The core's kernels with OpenCV, numpy and Python, without numba: the same functions, the
same arguments, the same results to the bit as :mod:`companion.core.kernels`.

What the real-time companion runs (``companion run``): numba's compiler and its LLVM take
about 100 MB of resident memory once loaded, two thirds of a Raspberry Pi 4 companion's
budget, and at a camera's 5 to 30 frames a second of 160x120 the compiled kernels' speed-up
does not matter (README, "Footprint"). Lockstep flights, the scoreboard
and replay keep the compiled ones (docs/design.md, "Two kernel sets").

Morphology as in MATLAB: pixels outside the image never erode (a border of 255). The scratch
arguments of the compiled kernels are accepted and, where OpenCV needs none, unused.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import NDArray

from companion.core.angles import wrap_rad

U8 = NDArray[np.uint8]
IntP = NDArray[np.intp]
F64 = NDArray[np.float64]


def binarize(red: U8, green: U8, blue: U8, a: int, b: int, c: int, d: int, out: U8) -> None:
    """out = 255 where a R - b G - c B >= d, else 0 (exact for |a|..|d| <= 2**14)."""
    f = (np.float32(a) * red.astype(np.float32) - np.float32(b) * green.astype(np.float32)
         - np.float32(c) * blue.astype(np.float32))
    np.multiply(f >= np.float32(d), 255, out=out, casting="unsafe")


def binarize_half_sum(red: U8, green: U8, blue: U8, k: int, out: U8) -> None:
    """out = 255 where R - (G + B) / 2 >= k, else 0: R >= k and R - k >= ceil((G + B) / 2)."""
    half_up = (green | blue) - ((green ^ blue) >> 1)
    k8 = np.uint8(k)
    ok = (red >= k8) & ((red - k8) >= half_up)
    np.multiply(ok, 255, out=out, casting="unsafe")


def binarize_red_dominant(red: U8, green: U8, blue: U8, k: int, out: U8) -> None:
    """out = 255 where R - (G + B) / 2 >= k and R >= G + B, else 0, in int16 (exact)."""
    r = red.astype(np.int16)
    gb = green.astype(np.int16) + blue.astype(np.int16)
    ok = (r + r - gb >= np.int16(2 * k)) & (r >= gb)
    np.multiply(ok, 255, out=out, casting="unsafe")


def _erode(src: U8, kernel: U8, anchor: tuple[int, int], out: U8) -> None:
    cv2.erode(src, kernel, dst=out, anchor=anchor, iterations=1,
              borderType=cv2.BORDER_CONSTANT, borderValue=255)


def erode_square(src: U8, k: int, anchor: int, rows: U8, cols: U8, out: U8) -> None:
    """out = erosion of ``src`` by a k x k square with its origin at (anchor, anchor)."""
    _erode(src, np.ones((k, k), np.uint8), (anchor, anchor), out)


def erode_star(src: U8, dy: IntP, dx: IntP, padded: U8, out: U8) -> None:
    """out = erosion of ``src`` by the offsets (dy[i], dx[i])."""
    pad = (padded.shape[0] - src.shape[0]) // 2
    kernel = np.zeros((2 * pad + 1, 2 * pad + 1), np.uint8)
    kernel[pad + dy, pad + dx] = 1
    _erode(src, kernel, (pad, pad), out)


def disc_survivors(
    img: U8, half: IntP, log2: IntP, candidates: U8, pyramid: U8
) -> tuple[int, int, int]:
    """(count, sum of rows, sum of cols) of the pixels the erosion of ``img`` by the kernel
    whose row d (-r..r) spans -half[d + r]..half[d + r] keeps, among those set in
    ``candidates``; ``candidates`` becomes the eroded image.

    As the compiled kernel does: each kernel row's segment is the AND of two power-of-two
    windows of a doubling pyramid (``log2[d + r]`` the largest j with 2**j <= its length), here
    in numpy slices over the candidates' box alone; its pixels see no farther than r beyond it,
    and beyond the image the border is set.
    """
    if not cv2.countNonZero(candidates):
        return 0, 0, 0
    h, w = img.shape
    r = half.size // 2
    x0, y0, bw, bh = cv2.boundingRect(candidates)
    y1, x1 = y0 + bh, x0 + bw
    top, left = y0 - r, x0 - r  # padded[i, j] is img[top + i, left + j], 255 outside the image
    padded = np.full((bh + 2 * r, bw + 2 * r), 255, np.uint8)
    src = img[max(top, 0) : min(y1 + r, h), max(left, 0) : min(x1 + r, w)]
    padded[max(top, 0) - top : max(top, 0) - top + src.shape[0],
           max(left, 0) - left : max(left, 0) - left + src.shape[1]] = src
    levels = [padded]  # levels[j][:, c] = AND of padded[:, c .. c + 2**j - 1]
    for j in range(1, int(log2.max()) + 1):
        prev, span = levels[-1], 1 << (j - 1)
        levels.append(prev[:, :-span] & prev[:, span:])
    keep = candidates[y0:y1, x0:x1]
    for i, (wd, j) in enumerate(zip(half.tolist(), log2.tolist(), strict=True)):
        level, c0 = levels[j], r - wd  # the window of box column 0 starts at padded col c0
        c1 = c0 + 2 * wd + 1 - (1 << j)
        rows = slice(i, i + bh)  # kernel row d = i - r of box row 0 is padded row i
        keep &= level[rows, c0 : c0 + bw] & level[rows, c1 : c1 + bw]
    ys, xs = np.nonzero(keep)
    return int(ys.size), int(ys.sum()) + y0 * int(ys.size), int(xs.sum()) + x0 * int(xs.size)


def sector_sums(mask: U8, index: IntP, rows: IntP, cols: IntP) -> tuple[int, int, int]:
    """(count, sum of rows, sum of cols) of the set pixels of ``mask`` at flat ``index``."""
    hit = mask.reshape(-1)[index] != 0
    return int(np.count_nonzero(hit)), int(rows[hit].sum()), int(cols[hit].sum())


def ring_sums(mask: U8, base: int, ring: IntP, bearing: F64, dr: IntP, dc: IntP,
              heading_rad: float, half_angle_rad: float) -> tuple[int, int, int]:
    """(count, sum of dr, sum of dc) of the set pixels of ``mask`` at flat ``base + ring[i]``
    whose ``bearing[i]`` lies within ``half_angle_rad`` of ``heading_rad``."""
    near = np.abs(wrap_rad(bearing - heading_rad)) <= half_angle_rad
    on = mask.reshape(-1)[base + ring[near]] > 0
    return int(np.count_nonzero(on)), int(dr[near][on].sum()), int(dc[near][on].sum())


def nearest_on_polyline(segments: F64, north_m: float, east_m: float) -> float:
    """Arc length of the point nearest (north, east) on a polyline, 0 with no segment (rows:
    start (north, east), its (d_north, d_east), max(length^2, 1e-12), length, arc length at the
    start; the first nearest wins), in Python floats."""
    best_d2, best_s = math.inf, 0.0
    for an, ae, sn, se, len2, length, arc in segments.tolist():
        u = ((north_m - an) * sn + (east_m - ae) * se) / len2
        u = 0.0 if u < 0.0 else (1.0 if u > 1.0 else u)
        dn, de = an + u * sn - north_m, ae + u * se - east_m
        d2 = dn * dn + de * de
        if d2 < best_d2:
            best_d2, best_s = d2, arc + u * length
    return best_s


def rows_within(points: F64, north_m: float, east_m: float, dist2_m2: float) -> F64:
    """The rows (north, east) of ``points`` (n, 2) within sqrt(``dist2_m2``) of (north, east),
    in order."""
    d2 = (points[:, 0] - north_m) ** 2 + (points[:, 1] - east_m) ** 2
    return points[d2 <= dist2_m2]


def far_from_all(north: F64, east: F64, points: F64, dist2_m2: float) -> NDArray[np.bool_]:
    """Which (north[i], east[i]) lie farther than sqrt(``dist2_m2``) from every row of
    ``points`` (n, 2) (a NaN distance: not far, as numpy's min propagates NaN)."""
    dn, de = north[:, None] - points[None, :, 0], east[:, None] - points[None, :, 1]
    far: NDArray[np.bool_] = (dn * dn + de * de).min(axis=1) > dist2_m2
    return far
