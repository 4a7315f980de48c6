"""Exact erosion by a disc-like kernel: one centred run of pixels per row (a disc, an ellipse).

A star of the kernel's rim points (a necessary condition, one vectorised pass) picks
the candidates; :func:`companion.core.kernels.disc_survivors` decides them exactly. On the
paper's frames the star rejects the 10 cm line everywhere, so the exact test runs on the
marker alone. Morphology as in MATLAB: pixels outside the image never erode.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from companion.core.kernel_set import Kernels, compiled

U8 = NDArray[np.uint8]
IntP = NDArray[np.intp]
Sums = tuple[int, int, int]  # pixel count, sum of rows, sum of cols

STAR_POINTS = 8  # rim points of the pre-test (kernels.erode_star's 8): on a disc, it rejects
# lines narrower than ~0.92 x 2r


def disc_rows(radius2: int) -> list[int]:
    """Half-widths of the rows d = -r..r of the disc {dx^2 + dy^2 <= radius2}."""
    r = math.isqrt(radius2)
    return [math.isqrt(radius2 - d * d) for d in range(-r, r + 1)]


def kernel_rows(kernel: U8) -> list[int]:
    """Half-widths of the rows of a (2r + 1)-square kernel made of centred runs (cv2's ellipse)."""
    half = [(int(np.count_nonzero(row)) - 1) // 2 for row in kernel]
    r = len(half) // 2
    for row, wd in zip(kernel, half, strict=True):
        if wd < 0 or not row[r - wd : r + wd + 1].all() or np.count_nonzero(row) != 2 * wd + 1:
            raise ValueError("kernel rows must be single runs centred on the middle column")
    return half


def star_offsets(half: list[int], points: int) -> tuple[IntP, IntP]:
    """(dy, dx): the kernel's farthest pixel along each of ``points`` rays from its centre
    (rays of a small kernel may share a pixel: then it comes more than once)."""
    r = len(half) // 2
    star: list[tuple[int, int]] = []
    for i in range(points):
        a = 2.0 * math.pi * i / points
        for rad in np.arange(r, -0.25, -0.25).tolist():
            dy, dx = round(rad * math.sin(a)), round(rad * math.cos(a))
            if abs(dy) <= r and abs(dx) <= half[dy + r]:
                star.append((dy, dx))
                break
    dy, dx = np.array(star, np.intp).T
    return np.ascontiguousarray(dy), np.ascontiguousarray(dx)


class DiscErosion:
    """Erosion of (H, W) 0/255 images by the kernel whose row d spans -half[d]..half[d]."""

    def __init__(self, half: list[int], height_px: int, width_px: int,
                 kernels: Kernels | None = None) -> None:
        self._kernels = kernels or compiled()
        self.radius_px = r = len(half) // 2
        self._half = np.array(half, np.intp)
        self._log2 = np.array([(2 * wd + 1).bit_length() - 1 for wd in half], np.intp)
        self._star = star_offsets(half, STAR_POINTS)
        self._padded = np.full((height_px + 2 * r, width_px + 2 * r), 255, np.uint8)
        self._survivors = np.empty((height_px, width_px), np.uint8)
        self._pyramid = np.empty(
            (int(self._log2.max()) + 1, height_px, width_px + 2 * r), np.uint8
        )

    def erode(self, img: U8) -> tuple[U8, Sums]:
        """The eroded image (a buffer reused by the next call) and (count, sum rows, sum cols)."""
        self._kernels.erode_star(img, *self._star, self._padded, self._survivors)
        sums = self._kernels.disc_survivors(img, self._half, self._log2, self._survivors,
                                            self._pyramid)
        return self._survivors, sums
