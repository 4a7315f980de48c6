"""The core's two kernel sets (the IPS's per-pixel loops, the tracker's and the trajectory's
hot loops), one interface: :mod:`companion.core.kernels` (compiled with numba: lockstep, the
scoreboard, replay) and :mod:`companion.core.kernels_opencv` (OpenCV, numpy and Python: the
real-time companion, without numba's memory). Both give the same results to the bit
(docs/design.md, "Two kernel sets")."""

from __future__ import annotations

from typing import Protocol, cast

import numpy as np
from numpy.typing import NDArray

U8 = NDArray[np.uint8]
IntP = NDArray[np.intp]
F64 = NDArray[np.float64]

EXACT_COEFFICIENT = 2**14  # colour coefficients up to this keep float32 sums exact (< 2**24)


class Kernels(Protocol):
    """What the IPS and the disc erosion call; each function is documented in both modules."""

    def binarize(self, red: U8, green: U8, blue: U8, a: int, b: int, c: int, d: int,
                 out: U8) -> None: ...

    def binarize_half_sum(self, red: U8, green: U8, blue: U8, k: int, out: U8) -> None: ...

    def binarize_red_dominant(self, red: U8, green: U8, blue: U8, k: int, out: U8) -> None: ...

    def erode_square(self, src: U8, k: int, anchor: int, rows: U8, cols: U8,
                     out: U8) -> None: ...

    def erode_star(self, src: U8, dy: IntP, dx: IntP, padded: U8, out: U8) -> None: ...

    def disc_survivors(self, img: U8, half: IntP, log2: IntP, candidates: U8,
                       pyramid: U8) -> tuple[int, int, int]: ...

    def sector_sums(self, mask: U8, index: IntP, rows: IntP,
                    cols: IntP) -> tuple[int, int, int]: ...

    def ring_sums(self, mask: U8, base: int, ring: IntP, bearing: F64, dr: IntP, dc: IntP,
                  heading_rad: float, half_angle_rad: float) -> tuple[int, int, int]: ...

    def nearest_on_polyline(self, segments: F64, north_m: float, east_m: float) -> float: ...

    def rows_within(self, points: F64, north_m: float, east_m: float,
                    dist2_m2: float) -> F64: ...

    def far_from_all(self, north: F64, east: F64, points: F64,
                     dist2_m2: float) -> NDArray[np.bool_]: ...


def compiled() -> Kernels:
    """The compiled kernels (numba is imported here, and their machine code loaded)."""
    from companion.core import kernels

    return cast(Kernels, kernels)


def opencv() -> Kernels:
    """The OpenCV kernels: no numba."""
    from companion.core import kernels_opencv

    return cast(Kernels, kernels_opencv)
