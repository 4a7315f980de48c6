"""Property tests of the IPS on arbitrary input: any array (any shape, dtype, layout, values)
gives a result or a FrameError, and every result on a frame of any content is finite and
consistent (redline-fuzz's frames target does the same at volume)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from companion.core.ips import FrameError, ImageProcessor
from companion.core.params import IpsParams
from tests.support.strategies import properties

W, H = 32, 24  # small: the radii scale with the width
IPS = ImageProcessor(IpsParams(), W, H)
DTYPES = st.sampled_from([np.uint8, np.int8, np.uint16, np.float32, np.float64, np.bool_])
ANY_ARRAY = hnp.arrays(DTYPES, hnp.array_shapes(min_dims=0, max_dims=4, min_side=0, max_side=40))
FRAMES = hnp.arrays(np.uint8, (H, W, 3))
VIEWS = hnp.arrays(np.uint8, (2 * H, 2 * W, 3)).map(lambda a: a[::2, ::2])  # not contiguous


@properties(200)
@given(st.one_of(ANY_ARRAY, st.none(), st.text(max_size=4), st.lists(st.integers(), max_size=4)))
def test_anything_is_processed_or_refused_with_a_frame_error(frame: object) -> None:
    try:
        result = IPS.process(frame)  # type: ignore[arg-type]  # what is tested
    except FrameError:
        return
    assert result.mask.shape == (H, W)


@properties(150)
@given(st.one_of(FRAMES, VIEWS), st.booleans())
def test_every_result_is_finite_and_consistent(frame: np.ndarray, marker: bool) -> None:
    IPS.reset()
    r = IPS.process(frame, detect_marker=marker)
    numbers = [*r.error_px, *r.marker_error_px, *(r.vtp_rc or ()), *(r.marker_rc or ())]
    assert all(math.isfinite(v) for v in numbers)
    assert r.flag_vtp is (r.vtp_rc is not None) is (r.bearing_rad is not None)
    assert r.flag_marker is (r.marker_rc is not None)
    assert r.mask.shape == (H, W) and set(np.unique(r.mask)) <= {0, 255}
    if r.vtp_rc is not None:
        d = math.dist(r.vtp_rc, r.centre_rc)
        assert d <= r.annulus_px[1] + 1e-9  # a centroid of annulus pixels: inside its disc
        assert r.bearing_rad is not None and -math.pi <= r.bearing_rad <= math.pi
