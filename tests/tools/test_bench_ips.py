"""redline-bench-ips: the IPS and Canny+Hough timings per frame size, as a table or JSON."""

from __future__ import annotations

import json

import pytest

from redline_tools.bench.ips import main

SIZES = ["160x120", "640x480"]


def test_json_times_both_sizes(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--frames", "24", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert (report["frames"], report["preset"], report["cv2_threads"]) == (24, "paper", 1)
    assert list(report["sizes"]) == SIZES
    for size in report["sizes"].values():
        for part in ("ips", "ips_line_frames", "ips_marker_frames", "canny_hough"):
            assert 0 < size[part]["median_us"] <= size[part]["p99_us"]
        assert size["ratio_ips_to_hough"] == pytest.approx(
            size["ips"]["median_us"] / size["canny_hough"]["median_us"])
        assert size["meets_target"] == (size["ips"]["median_us"] <= size["target_median_us"])


def test_table(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--frames", "24", "--preset", "authors"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("IPS (preset authors, marker on, compiled kernels) vs "
                               "Canny+HoughLinesP; ")
    assert lines[0].endswith(", 1 thread, 24 frames")
    assert [line.split()[0] for line in lines[2:4]] == SIZES
    assert lines[4].startswith("(microseconds per frame")


def test_frames_below_one_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--frames", "0"])
    assert exc.value.code == 2
    assert "redline-bench-ips: error: --frames must be >= 1" in capsys.readouterr().err


def test_the_opencv_kernels_are_timed_too(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--frames", "24", "--kernels", "opencv", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["kernels"] == "opencv"
    assert all(size["ips"]["median_us"] > 0 for size in report["sizes"].values())
