"""Image processing system (IPS): paper Algorithm 2, exact, with compiled kernels.

Steps, as in the paper: F = R - G/G_G - B/G_B (signed, exact rational arithmetic), binary =
F >= K_T, erosion with a square kernel, then the virtual target point (VTP) = centroid of the
eroded path pixels inside an annulus around the image centre, limited to a sector of total
width Theta around the previous VTP bearing; the end marker = centroid of all pixels that
survive an erosion of the binary image with a disc.

Conventions: e_x = -(row - row_c) (image up = body forward), e_y = col - col_c (image right =
body right), bearing_rad = atan2(e_y, e_x). Pixel sizes in :class:`IpsParams` hold for
``reference_width_px`` and scale with the frame width (radii, square kernel side, disc).
Morphology as in MATLAB, which the authors' model uses: pixels outside the image erode
nothing, an even k x k kernel has its origin at 0-based index (k - 1) // 2, and the disc is
{dx^2 + dy^2 <= floor(r^2)}.

Speed, with results identical to the plain algorithm (the tests compare the two): the
per-pixel work runs in :mod:`companion.core.kernels` (numba); cv2.split de-interleaves the
colour planes; the VTP reads the eroded mask only at the annulus pixels, pre-sorted by
bearing, so a sector is one slice; the disc erosion is :class:`DiscErosion`'s.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from fractions import Fraction
from typing import cast

import cv2
import numpy as np
from numpy.typing import NDArray

from companion.core.angles import TWO_PI, wrap_rad
from companion.core.disc_erosion import DiscErosion, Sums, disc_rows
from companion.core.kernel_set import EXACT_COEFFICIENT, Kernels, compiled
from companion.core.params import IpsParams

U8 = NDArray[np.uint8]


class FrameError(ValueError):
    """A frame is not an (H, W, 3) uint8 RGB image of the processor's size."""


@dataclass(frozen=True, slots=True)
class IpsResult:
    """What one frame produced, with everything an overlay needs."""

    flag_vtp: bool  # path pixels found inside the sector
    vtp_rc: tuple[float, float] | None  # VTP (row, col), pixels
    error_px: tuple[float, float]  # (e_x, e_y) of the VTP; (0, 0) without VTP
    bearing_rad: float | None  # atan2(e_y, e_x) of the VTP
    sector: tuple[float | None, float]  # (centre_rad, width_rad) searched; None = whole annulus
    flag_marker: bool  # something survived the disc erosion
    marker_rc: tuple[float, float] | None  # centroid (row, col) of the survivors
    marker_error_px: tuple[float, float]  # (e_x, e_y) of the marker; (0, 0) without marker
    mask: U8  # (H, W) eroded binary image: 255 path, 0 background
    centre_rc: tuple[float, float]  # annulus centre (row, col) = ((H-1)/2, (W-1)/2)
    annulus_px: tuple[float, float]  # (r_min, r_max) at this frame size
    path_pixels: int  # eroded path pixels inside the sector
    marker_pixels: int  # pixels that survived the disc erosion
    marker_checked: bool  # detect_marker was requested


def colour_coefficients(params: IpsParams) -> tuple[int, int, int, int] | None:
    """Integers (a, b, c, d) with F >= K_T  <=>  a R - b G - c B >= d; None if too large."""
    inv_g, inv_b = 1 / Fraction(params.green_divisor), 1 / Fraction(params.blue_divisor)
    lcm = math.lcm(inv_g.denominator, inv_b.denominator)
    coef = (Fraction(lcm), inv_g * lcm, inv_b * lcm, Fraction(lcm * params.threshold))
    if any(abs(c) > EXACT_COEFFICIENT for c in coef):
        return None
    return int(coef[0]), int(coef[1]), int(coef[2]), int(coef[3])


class ImageProcessor:
    """Paper Algorithm 2 on ``width_px`` x ``height_px`` RGB frames; remembers the last bearing.

    Construction compiles the kernels (or loads them from numba's cache), so the first frame
    is as fast as the others. ``kernels``: the kernel set (default: the compiled one;
    :mod:`companion.core.kernels_opencv`: the same results without numba).
    """

    def __init__(self, params: IpsParams, width_px: int, height_px: int,
                 kernels: Kernels | None = None) -> None:
        if int(width_px) < 8 or int(height_px) < 8:
            raise ValueError(f"frame size {width_px}x{height_px} px too small; need >= 8x8")
        self.params = params
        self.kernels = kernels = kernels or compiled()
        self.width_px = w = int(width_px)
        self.height_px = h = int(height_px)
        scale = w / params.reference_width_px
        # The optical centre, pixel centres at integers. The paper's "row 60, col 80" of a
        # 160x120 frame is this centre to within the half pixel its 1-based indexing leaves open.
        self.centre_rc = ((h - 1) / 2.0, (w - 1) / 2.0)
        self.r_min_px = params.r_min_px * scale
        self.r_max_px = params.r_max_px * scale
        self._erosion_px = k = round(params.erosion_px * scale) if params.erosion_px > 0 else 0
        self._anchor = (k - 1) // 2
        radius = params.marker_erosion_radius_px * scale
        self._disc = DiscErosion(disc_rows(math.floor(radius * radius + 1e-9)), h, w, kernels)
        self._coef = colour_coefficients(params)
        self._half_sum = params.green_divisor == params.blue_divisor == 2  # the paper's
        self._full_shape = (h, w, 3)
        # Scratch memory reused every frame (fresh large arrays cost page faults).
        self._planes = tuple(np.empty((h, w), np.uint8) for _ in range(3))
        self._bin = np.empty((h, w), np.uint8)
        self._rows = np.empty((2, h * (w + max(k, 1) - 1)), np.uint8)
        self._cols = np.empty((2, (h + max(k, 1) - 1) * w), np.uint8)
        self._init_annulus()
        self._bearing: float | None = None
        self.process(np.zeros(self._full_shape, np.uint8))  # compile or load the kernels
        self.reset()

    # ----------------------------------------------------------------- set-up
    def _init_annulus(self) -> None:
        h, w = self.height_px, self.width_px
        rc, cc = self.centre_rc
        rr, cols = np.mgrid[0:h, 0:w]
        d2 = (rr - rc) ** 2 + (cols - cc) ** 2
        inside = (d2 >= self.r_min_px**2) & (d2 <= self.r_max_px**2)
        row, col = rr[inside].astype(np.float64), cols[inside].astype(np.float64)
        theta = np.arctan2(col - cc, -(row - rc))
        order = np.argsort(theta, kind="stable")
        self._ann_theta: list[float] = theta[order].tolist()
        self._ann_n = len(order)
        # Sorted by bearing and doubled, so a sector across +-pi is one slice.
        self._ann_row = np.tile(row.astype(np.intp)[order], 2)
        self._ann_col = np.tile(col.astype(np.intp)[order], 2)
        self._ann_idx = self._ann_row * w + self._ann_col

    # ------------------------------------------------------------------ steps
    def _binarize(self, rgb: U8) -> U8:
        """The binary image: 255 where R - G/G_G - B/G_B >= K_T (and, if ``red_dominant``,
        R >= G + B), else 0 (exact)."""
        if self._coef is None:  # no small integer form: float64
            p = self.params
            f = rgb[..., 0] - rgb[..., 1] / p.green_divisor - rgb[..., 2] / p.blue_divisor
            self._bin[...] = np.where(f >= p.threshold, 255, 0)
        else:
            red, green, blue = self._planes
            cv2.split(rgb, [red, green, blue])
            k, threshold = self.kernels, self.params.threshold
            if self.params.red_dominant:
                k.binarize_red_dominant(red, green, blue, threshold, self._bin)
            elif self._half_sum:
                k.binarize_half_sum(red, green, blue, threshold, self._bin)
            else:
                k.binarize(red, green, blue, *self._coef, self._bin)
        return self._bin

    def _vtp(self, mask: U8, centre: float | None) -> tuple[int, float, float, float]:
        """(count, mean row, mean col, sector width) of eroded path pixels in the sector."""
        n, width = self._ann_n, self.params.sector_rad
        if centre is None or width >= TWO_PI:
            start, stop, width = 0, n, TWO_PI
        else:
            lo, hi, th = centre - width / 2, centre + width / 2, self._ann_theta
            if lo < -math.pi:
                start, stop = bisect.bisect_left(th, lo + TWO_PI), n + bisect.bisect_right(th, hi)
            elif hi > math.pi:
                start = bisect.bisect_left(th, lo)
                stop = n + bisect.bisect_right(th, hi - TWO_PI)
            else:
                start, stop = bisect.bisect_left(th, lo), bisect.bisect_right(th, hi)
        count, row_sum, col_sum = self.kernels.sector_sums(
            mask, self._ann_idx[start:stop], self._ann_row[start:stop], self._ann_col[start:stop]
        )
        if not count:
            return 0, 0.0, 0.0, width
        return count, row_sum / count, col_sum / count, width

    # ----------------------------------------------------------------- public
    @property
    def bearing_rad(self) -> float | None:
        """Sector centre for the next frame (last VTP bearing); None = whole annulus."""
        return self._bearing

    def reset(self) -> None:
        """Forget the last bearing: the next frame is searched like the first one."""
        b = self.params.initial_bearing_rad
        self._bearing = None if b is None else wrap_rad(b)

    def check_frame(self, frame_rgb: object) -> U8:
        """The frame as a C-contiguous (H, W, 3) uint8 array; else :class:`FrameError`."""
        if (
            type(frame_rgb) is np.ndarray
            and frame_rgb.shape == self._full_shape
            and frame_rgb.dtype == np.uint8
            and frame_rgb.flags.c_contiguous
        ):
            return cast(U8, frame_rgb)
        if not isinstance(frame_rgb, np.ndarray):
            raise FrameError(f"frame must be a numpy array, got {type(frame_rgb).__name__}")
        if frame_rgb.dtype != np.uint8:
            raise FrameError(f"frame dtype is {frame_rgb.dtype}; expected uint8 RGB (0..255)")
        if frame_rgb.ndim != 3 or frame_rgb.shape[2] != 3:
            raise FrameError(
                f"frame shape is {frame_rgb.shape}; expected (H, W, 3) RGB "
                "(convert grey or RGBA frames with cv2.cvtColor first)"
            )
        if frame_rgb.shape[:2] != (self.height_px, self.width_px):
            raise FrameError(
                f"frame is {frame_rgb.shape[1]}x{frame_rgb.shape[0]} px; this processor was "
                f"built for {self.width_px}x{self.height_px}"
            )
        frame = frame_rgb if frame_rgb.flags.c_contiguous else np.ascontiguousarray(frame_rgb)
        return cast(U8, frame)

    def process(self, frame_rgb: U8, detect_marker: bool = True) -> IpsResult:
        """Run Algorithm 2 on one RGB frame; a VTP found becomes the next sector centre."""
        binary = self._binarize(self.check_frame(frame_rgb))
        mask = np.empty_like(binary)
        if self._erosion_px > 1:
            self.kernels.erode_square(binary, self._erosion_px, self._anchor, self._rows,
                                      self._cols, mask)
        else:
            np.copyto(mask, binary)
        marker = self._disc.erode(binary)[1] if detect_marker else (0, 0, 0)
        return self._result(mask, detect_marker, marker)

    def _result(self, mask: U8, detect_marker: bool, marker: Sums) -> IpsResult:
        rc, cc = self.centre_rc
        centre = self._bearing
        count, row, col, width = self._vtp(mask, centre)
        vtp_rc = error = bearing = None
        if count:
            vtp_rc, error = (row, col), (rc - row, col - cc)
            bearing = self._bearing = math.atan2(error[1], error[0])
        m_count, sum_r, sum_c = marker
        m_rc = (sum_r / m_count, sum_c / m_count) if m_count else None
        return IpsResult(
            flag_vtp=count > 0,
            vtp_rc=vtp_rc,
            error_px=error or (0.0, 0.0),
            bearing_rad=bearing,
            sector=(centre, width),
            flag_marker=m_count > 0,
            marker_rc=m_rc,
            marker_error_px=(rc - m_rc[0], m_rc[1] - cc) if m_rc else (0.0, 0.0),
            mask=mask,
            centre_rc=self.centre_rc,
            annulus_px=(self.r_min_px, self.r_max_px),
            path_pixels=count,
            marker_pixels=m_count,
            marker_checked=detect_marker,
        )
