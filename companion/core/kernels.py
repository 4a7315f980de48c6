"""The IPS's per-pixel loops, compiled with numba: colour test, square erosion, disc erosion
(:mod:`companion.core.kernels_opencv` gives the same results without numba); and the
trajectory's two hot loops, a chain step's ring and a map's nearest point (the same floats as in
Python: numba fuses no multiply-add, and its float ``%`` is Python's).

Morphology as in MATLAB (the authors' model): pixels outside the image never erode. Images
are 0/255 uint8; an erosion is a bitwise AND over its kernel. Every function is exact and
writes into arrays the caller owns (it allocates a row at most). Compiled once per machine
(``cache=True``) and loaded from numba's cache afterwards.

Written so that LLVM vectorises the inner loops, which run along contiguous rows:
- offsets go into slices, never into an index (an index that may be negative costs a
  wrap-around test per element, which stops vectorisation);
- copies and fills are explicit loops (numba's slice assignment is ~10x slower);
- colour arithmetic stays narrow, uint8 for the paper's G_G = G_B = 2 and float32 otherwise
  (numba widens integer arithmetic to 64 bits, four lanes to a vector instead of 32).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, TypeVar, cast

import numba
import numpy as np
from numpy.typing import NDArray

from companion.core.angles import TWO_PI

F = TypeVar("F", bound=Callable[..., Any])
U8 = NDArray[np.uint8]
IntP = NDArray[np.intp]


def _jit(fn: F) -> F:
    """numba's njit, typed for mypy: no Python objects, no GIL, cached on disk."""
    return cast(F, numba.njit(cache=True, nogil=True)(fn))


@_jit
def _fill(dst: U8, value: int) -> None:
    v = np.uint8(value)
    for i in range(dst.size):
        dst[i] = v


@_jit
def _copy(src: U8, dst: U8) -> None:
    for i in range(src.size):
        dst[i] = src[i]


@_jit
def binarize(red: U8, green: U8, blue: U8, a: int, b: int, c: int, d: int, out: U8) -> None:
    """out = 255 where a R - b G - c B >= d, else 0, on (H, W) colour planes.

    Exact for integers |a|, |b|, |c|, |d| <= EXACT_COEFFICIENT (companion.core.kernel_set).
    """
    af, bf, cf, df = np.float32(a), np.float32(b), np.float32(c), np.float32(d)
    for y in range(out.shape[0]):
        r, g, bl, dst = red[y], green[y], blue[y], out[y]
        for x in range(dst.size):
            f = af * np.float32(r[x]) - bf * np.float32(g[x]) - cf * np.float32(bl[x])
            dst[x] = np.uint8(255) if f >= df else np.uint8(0)


@_jit
def binarize_half_sum(red: U8, green: U8, blue: U8, k: int, out: U8) -> None:
    """out = 255 where R - (G + B) / 2 >= k, else 0: the paper's G_G = G_B = 2, in uint8.

    For integers, R - k >= (G + B) / 2 <=> R >= k and R - k >= ceil((G + B) / 2), and
    ceil((G + B) / 2) = (G | B) - ((G ^ B) >> 1) never leaves 0..255.
    """
    k8, one = np.uint8(k), np.uint8(1)
    for y in range(out.shape[0]):
        r, g, bl, dst = red[y], green[y], blue[y], out[y]
        for x in range(dst.size):
            half_up = np.uint8(np.uint8(g[x] | bl[x]) - np.uint8(np.uint8(g[x] ^ bl[x]) >> one))
            red_enough = (r[x] >= k8) & (np.uint8(r[x] - k8) >= half_up)
            dst[x] = np.uint8(255) if red_enough else np.uint8(0)


@_jit
def binarize_red_dominant(red: U8, green: U8, blue: U8, k: int, out: U8) -> None:
    """out = 255 where R - (G + B) / 2 >= k and R >= G + B, else 0, in int16 (exact).

    The second test is a chromaticity one: it holds for the same surface at any exposure, and
    never for a grey floor, however bright, dark or textured (docs/algorithm.md, "Red at any
    light").
    """
    k2 = np.int16(2 * k)
    for y in range(out.shape[0]):
        r, g, bl, dst = red[y], green[y], blue[y], out[y]
        for x in range(dst.size):
            ri, gb = np.int16(r[x]), np.int16(g[x]) + np.int16(bl[x])
            red_enough = (ri + ri - gb >= k2) & (ri >= gb)
            dst[x] = np.uint8(255) if red_enough else np.uint8(0)


@_jit
def _and_ahead(src: U8, dst: U8, span: int) -> None:
    """dst[i] = src[i] & src[i + span] (1-D)."""
    ahead = src[span:]
    for i in range(ahead.size):
        dst[i] = src[i] & ahead[i]


@_jit
def _and_windows(buf: U8, k: int, stride: int) -> tuple[int, int]:
    """Doubling: AND buf[0] over windows of P entries ``stride`` apart (P = the largest power
    of two <= k), buf[0] and buf[1] taking turns. Returns (which, lag): buf[which][i] &
    buf[which][i + lag * stride] is the AND of the k entries i, i + stride, ..."""
    span, cur = 1, 0
    while 2 * span <= k:
        _and_ahead(buf[cur], buf[1 - cur], span * stride)
        cur, span = 1 - cur, 2 * span
    return cur, k - span


@_jit
def erode_square(src: U8, k: int, anchor: int, rows: U8, cols: U8, out: U8) -> None:
    """out = erosion of ``src`` by a k x k square with its origin at (anchor, anchor).

    Scratch, flat: ``rows`` (2, H * (W + k - 1)) holds the image padded left and right,
    ``cols`` (2, (H + k - 1) * W) padded above and below; the padding is 255.
    """
    h, w = src.shape
    n = w + k - 1
    padded = rows[0]
    for y in range(h):
        row = padded[y * n : (y + 1) * n]
        _fill(row[:anchor], 255)
        _copy(src[y], row[anchor:])
        _fill(row[anchor + w :], 255)
    cur, lag = _and_windows(rows, k, 1)
    res, stacked = rows[cur], cols[0]
    _fill(stacked[: anchor * w], 255)
    _fill(stacked[(anchor + h) * w :], 255)
    for y in range(h):
        left, right = res[y * n : y * n + w], res[y * n + lag :]
        dst = stacked[(anchor + y) * w :]
        for x in range(w):
            dst[x] = left[x] & right[x]
    cur, lag = _and_windows(cols, k, w)
    res = cols[cur]
    for y in range(h):
        top, below, dst = res[y * w : (y + 1) * w], res[(y + lag) * w :], out[y]
        for x in range(w):
            dst[x] = top[x] & below[x]


@_jit
def erode_star(src: U8, dy: IntP, dx: IntP, padded: U8, out: U8) -> None:
    """out = erosion of ``src`` by the 8 offsets (dy[i], dx[i]), in one pass.

    ``padded``: scratch (H + 2 pad, W + 2 pad) whose border the caller set to 255 (outside
    the image), pad >= every |offset|; the image is copied into its middle.
    """
    h, w = src.shape
    pad = (padded.shape[0] - h) // 2
    for y in range(h):
        _copy(src[y], padded[pad + y, pad : pad + w])
    for y in range(h):
        r0 = padded[pad + y + dy[0], pad + dx[0] :]
        r1 = padded[pad + y + dy[1], pad + dx[1] :]
        r2 = padded[pad + y + dy[2], pad + dx[2] :]
        r3 = padded[pad + y + dy[3], pad + dx[3] :]
        r4 = padded[pad + y + dy[4], pad + dx[4] :]
        r5 = padded[pad + y + dy[5], pad + dx[5] :]
        r6 = padded[pad + y + dy[6], pad + dx[6] :]
        r7 = padded[pad + y + dy[7], pad + dx[7] :]
        dst = out[y]
        for x in range(w):
            dst[x] = r0[x] & r1[x] & r2[x] & r3[x] & r4[x] & r5[x] & r6[x] & r7[x]


@_jit
def _any(line: U8) -> bool:
    top = np.uint8(0)
    for x in range(line.size):
        top = max(top, line[x])  # a max reduction vectorises; an OR reduction does not
    return bool(top > 0)


@_jit
def _bounding_box(img: U8) -> tuple[int, int, int, int]:
    """(first row, last row, first col, last col) of the set pixels; last row -1 if none."""
    h, w = img.shape
    cols = np.zeros(w, np.uint8)  # OR of all rows
    y0, y1 = h, -1
    for y in range(h):
        line = img[y]
        if _any(line):
            y0, y1 = min(y0, y), y
            for x in range(w):
                cols[x] |= line[x]
    x0, x1 = w, -1
    for x in range(w):
        if cols[x]:
            x0, x1 = min(x0, x), x
    return y0, y1, x0, x1


@_jit
def _segment_pyramid(img: U8, r: int, y0: int, y1: int, x0: int, x1: int, pyramid: U8) -> None:
    """pyramid[j, y, c] = AND of img[y, c - r .. c - r + 2**j - 1] (outside the image: set)
    for rows y0..y1 - 1 and padded columns c = x0 .. x1 + 2r (image column = c - r)."""
    w = img.shape[1]
    n = x1 + 2 * r + 1 - x0
    for y in range(y0, y1):
        base = pyramid[0, y, x0 : x1 + 2 * r + 1]
        _fill(base, 255)
        lo, hi = max(x0, r), min(x1 + 2 * r + 1, w + r)  # padded columns inside the image
        _copy(img[y, lo - r : hi - r], base[lo - x0 :])
        for j in range(1, pyramid.shape[0]):
            span = 1 << (j - 1)
            prev, ahead = pyramid[j - 1, y, x0 : x0 + n], pyramid[j - 1, y, x0 + span : x0 + n]
            dst = pyramid[j, y, x0 : x0 + n]
            for c in range(n - span):
                dst[c] = prev[c] & ahead[c]


@_jit
def disc_survivors(
    img: U8, half: IntP, log2: IntP, candidates: U8, pyramid: U8
) -> tuple[int, int, int]:
    """(count, sum of rows, sum of cols) of the pixels the disc erosion of ``img`` keeps.

    Disc row d (-r..r) spans columns -half[d + r]..half[d + r]; log2[d + r] is the largest j
    with 2**j <= 2 half[d + r] + 1. Only pixels set in ``candidates`` (a necessary condition,
    e.g. an erosion by points of the disc) are decided, exactly, and ``candidates`` becomes
    the eroded image: the disc erosion is the AND over the disc's rows of erosions by their
    segments, each segment the AND of two power-of-two windows of a doubling pyramid
    (``pyramid``: scratch (log2.max() + 1, H, W + 2r)).
    """
    h = img.shape[0]
    r = half.size // 2
    y0, y1, x0, x1 = _bounding_box(candidates)
    if y1 < 0:
        return 0, 0, 0
    _segment_pyramid(img, r, max(y0 - r, 0), min(y1 + r + 1, h), x0, x1, pyramid)
    n = x1 + 1 - x0
    keep = np.empty(n, np.uint8)
    count = sum_r = sum_c = 0
    for y in range(y0, y1 + 1):
        _copy(candidates[y, x0 : x1 + 1], keep)
        d, d1 = max(-r, -y), min(r, h - 1 - y)
        while d <= d1 and _any(keep):
            wd, j = half[d + r], log2[d + r]
            row = pyramid[j, y + d]
            left, right = row[x0 + r - wd : x0 + r - wd + n], row[x0 + r + wd - (1 << j) + 1 :]
            for x in range(n):
                keep[x] &= left[x] & right[x]
            d += 1
        _copy(keep, candidates[y, x0 : x1 + 1])
        for x in range(n):
            if keep[x]:
                count += 1
                sum_r += y
                sum_c += x0 + x
    return count, sum_r, sum_c


@_jit
def sector_sums(mask: U8, index: IntP, rows: IntP, cols: IntP) -> tuple[int, int, int]:
    """(count, sum of rows, sum of cols) of the set pixels of ``mask`` at flat ``index``."""
    flat = mask.reshape(-1)
    count = sum_r = sum_c = 0
    for i in range(index.size):
        if flat[index[i]]:
            count += 1
            sum_r += rows[i]
            sum_c += cols[i]
    return count, sum_r, sum_c


@_jit
def ring_sums(
    mask: U8, base: int, ring: IntP, bearing: NDArray[np.float64], dr: IntP, dc: IntP,
    heading_rad: float, half_angle_rad: float,
) -> tuple[int, int, int]:
    """(count, sum of dr, sum of dc) of the set pixels of ``mask`` at flat ``base + ring[i]``
    whose ``bearing[i]`` lies within ``half_angle_rad`` of ``heading_rad``: one step of
    :meth:`companion.core.line_map.PixelChain.trace`. The angle is wrapped as
    :func:`companion.core.angles.wrap_rad` does, with Python's float modulo (numba's ``%``)."""
    flat = mask.reshape(-1)
    count = sum_r = sum_c = 0
    for i in range(ring.size):
        if flat[base + ring[i]] and abs(
            (bearing[i] - heading_rad + math.pi) % TWO_PI - math.pi
        ) <= half_angle_rad:
            count += 1
            sum_r += dr[i]
            sum_c += dc[i]
    return count, sum_r, sum_c


@_jit
def nearest_on_polyline(segments: NDArray[np.float64], north_m: float, east_m: float) -> float:
    """Arc length of the point nearest (north, east) on a polyline, 0 with no segment:
    :meth:`companion.core.line_map.LineMap.project`. ``segments`` rows: start (north, east),
    its (d_north, d_east), max(length^2, 1e-12), length, arc length at the start; the first
    nearest wins."""
    best_d2, best_s = math.inf, 0.0
    for i in range(segments.shape[0]):
        an, ae, sn, se = segments[i, 0], segments[i, 1], segments[i, 2], segments[i, 3]
        u = ((north_m - an) * sn + (east_m - ae) * se) / segments[i, 4]
        u = 0.0 if u < 0.0 else (1.0 if u > 1.0 else u)
        dn, de = an + u * sn - north_m, ae + u * se - east_m
        d2 = dn * dn + de * de
        if d2 < best_d2:
            best_d2, best_s = d2, segments[i, 6] + u * segments[i, 5]
    return best_s


@_jit
def rows_within(
    points: NDArray[np.float64], north_m: float, east_m: float, dist2_m2: float
) -> NDArray[np.float64]:
    """The rows (north, east) of ``points`` (n, 2) within sqrt(``dist2_m2``) of (north, east),
    in order: :meth:`companion.core.tracking.FlownPath.near`."""
    keep = np.empty(points.shape[0], np.bool_)
    for i in range(points.shape[0]):
        dn, de = points[i, 0] - north_m, points[i, 1] - east_m
        keep[i] = dn * dn + de * de <= dist2_m2
    return points[keep]


@_jit
def far_from_all(
    north: NDArray[np.float64], east: NDArray[np.float64], points: NDArray[np.float64],
    dist2_m2: float,
) -> NDArray[np.bool_]:
    """Which (north[i], east[i]) lie farther than sqrt(``dist2_m2``) from every row of
    ``points`` (n, 2), by the nearest's squared distance (a NaN one: not far, as numpy's min
    propagates NaN): :meth:`companion.core.tracking.PathTracker._fresh`."""
    far = np.empty(north.size, np.bool_)
    for i in range(north.size):
        nearest = math.inf
        for j in range(points.shape[0]):
            dn, de = north[i] - points[j, 0], east[i] - points[j, 1]
            d2 = dn * dn + de * de
            if d2 < nearest or d2 != d2:
                nearest = d2
                if d2 != d2:
                    break
        far[i] = nearest > dist2_m2
    return far
