"""Angles: wrapping to [-pi, pi), for one angle or an array of them."""

from __future__ import annotations

import math
from typing import overload

import numpy as np
from numpy.typing import NDArray

TWO_PI = 2.0 * math.pi


@overload
def wrap_rad(angle_rad: float) -> float: ...


@overload
def wrap_rad(angle_rad: NDArray[np.float64]) -> NDArray[np.float64]: ...


def wrap_rad(angle_rad: float | NDArray[np.float64]) -> float | NDArray[np.float64]:
    """The angle(s) in [-pi, pi)."""
    return (angle_rad + math.pi) % TWO_PI - math.pi
