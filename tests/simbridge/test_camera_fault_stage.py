"""The camera fault stage (``simbridge serve --camera-fault``): each kind in its window after
arming, seeded drops, ordered latency, and the option's usage errors."""

from __future__ import annotations

import numpy as np
import pytest

from simbridge.cli.main import main
from simbridge.sensors.camera_faults import (
    CameraFault,
    CameraFaultKind,
    CameraFaultStage,
    camera_fault_arg,
)

PERIOD_S = 0.2  # 5 Hz, the default camera
ARM_S = 1.0  # the vehicle arms this long after the first frame


def _frame(i: int) -> np.ndarray:
    frame = np.full((4, 6, 3), 100, np.uint8)
    frame[0, 0, 0] = i % 256
    return frame


def _fly(spec: str, seconds: float = 6.0, seed: int = 0,
         dt_s: float = 0.005) -> tuple[CameraFaultStage, list[tuple[float, float, np.ndarray]]]:
    """A frame every PERIOD_S, delivered through the stage stepped every ``dt_s``:
    (publish time, capture time, frame) of each one published."""
    stage = CameraFaultStage([camera_fault_arg(spec)], seed)
    out = []
    per_frame = round(PERIOD_S / dt_s)
    for k in range(round(seconds / dt_s)):
        now = k * dt_s
        delivered = [(now, _frame(k // per_frame))] if k % per_frame == 0 else []
        out += [(now, t, f) for t, f in stage.step(now, now >= ARM_S, delivered)]
    return stage, out


def _in_window(t: float, start: float, duration: float) -> bool:
    return ARM_S + start <= t + 1e-9 < ARM_S + start + duration


def test_freeze_repeats_the_frame_before_the_window_bit_for_bit() -> None:
    _, out = _fly("freeze:1:2")
    frozen = [f for now, _, f in out if _in_window(now, 1, 2)]
    before = [f for now, _, f in out if now < ARM_S + 1][-1]
    assert len(frozen) == 10 and all(np.array_equal(f, before) for f in frozen)
    after = [f for now, _, f in out if now >= ARM_S + 3]
    assert not np.array_equal(after[0], before)


@pytest.mark.parametrize(("kind", "level"), [("black", 0), ("white", 255)])
def test_black_and_white_frames_inside_the_window_only(kind: str, level: int) -> None:
    _, out = _fly(f"{kind}:0.5:1")
    for now, _, f in out:
        assert (f == level).all() == _in_window(now, 0.5, 1), now


def test_drop_loses_the_share_asked_seeded() -> None:
    stage, out = _fly("drop:0:1000:30", seconds=ARM_S + 1000)
    assert 0.27 <= stage.stats.dropped / 5000 <= 0.33
    assert len(out) == 5 + 5000 - stage.stats.dropped
    again, _ = _fly("drop:0:1000:30", seconds=ARM_S + 1000)
    other, _ = _fly("drop:0:1000:30", seconds=ARM_S + 1000, seed=1)
    assert again.stats == stage.stats != other.stats


def test_disconnect_is_said_for_its_window() -> None:
    stage = CameraFaultStage([camera_fault_arg("disconnect:2:1.5")], 0)
    seen = []
    for k in range(100):
        stage.step(k * 0.05, True, [])
        seen.append(stage.connected)
    assert seen == [not 2 <= k * 0.05 < 3.5 for k in range(100)]


def test_latency_spike_delays_frames_in_order() -> None:
    _, out = _fly("latency:1:1:400")
    for now, captured, _ in out:  # after the spike, frames still wait for those ahead
        late = now - captured
        if _in_window(captured, 1, 1):
            assert late == pytest.approx(0.4)
        elif captured < ARM_S + 1 or captured >= ARM_S + 2.4:
            assert late == pytest.approx(0.0, abs=1e-9)
    captures = [c for _, c, _ in out]
    assert captures == sorted(captures) and len(captures) == 30


def test_nothing_happens_before_arming() -> None:
    stage = CameraFaultStage([camera_fault_arg("black:0:100")], 0)
    assert stage.step(0.0, False, [(0.0, _frame(1))])[0][1][0, 0, 0] == 1
    assert (stage.step(0.2, True, [(0.2, _frame(2))])[0][1] == 0).all()


def test_the_option_reads_each_kind() -> None:
    assert camera_fault_arg("drop:3:4:60") == CameraFault(CameraFaultKind.DROP, 3.0, 4.0, 60.0)
    assert camera_fault_arg("freeze:0:2").value is None


@pytest.mark.parametrize(("spec", "message"), [
    ("smoke:1:2", "unknown camera fault 'smoke'; one of freeze, black, white, drop"),
    ("freeze:1", "want KIND:START:DURATION[:VALUE]"),
    ("freeze:a:2", "START, DURATION and VALUE are numbers"),
    ("freeze:-1:2", "freeze: START must be seconds >= 0, got -1.0"),
    ("black:1:0", "black: DURATION must be seconds > 0, got 0.0"),
    ("white:1:nan", "DURATION must be seconds > 0, got nan"),
    ("freeze:1:2:5", "freeze takes no VALUE"),
    ("drop:1:2", "drop needs VALUE, the percent of frames dropped, 0..100; got None"),
    ("drop:1:2:101", "drop needs VALUE"),
    ("latency:1:2:0", "latency needs VALUE, the extra delay in ms, > 0; got 0.0"),
])
def test_a_bad_camera_fault_is_a_usage_error(spec: str, message: str,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as stopped:
        main(["serve", "--camera-fault", spec])
    assert stopped.value.code == 2
    assert message in capsys.readouterr().err


def test_a_camera_fault_without_a_camera_is_refused(caplog: pytest.LogCaptureFixture) -> None:
    assert main(["serve", "--no-video", "--camera-fault", "black:1:2"]) == 2
    assert "--camera-fault needs the camera: drop --no-video" in caplog.text
