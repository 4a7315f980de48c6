"""redline-plot-flight: one PNG of four panels from a recorded flight."""

from __future__ import annotations

import sys
from pathlib import Path

import cv2
import pytest

from redline_tools.plot_flight import main

DATA = Path(__file__).resolve().parents[1] / "data"


def test_writes_a_png_and_prints_its_path(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("matplotlib")
    out = tmp_path / "plots" / "corner.png"
    assert main([str(DATA / "corner.mcap"), "--out", str(out)]) == 0
    assert capsys.readouterr().out == f"{out}\n"
    png = cv2.imread(str(out))
    assert png is not None and png.shape == (990, 1320, 3)  # 12 x 9 inches at 110 dpi
    assert len({tuple(px) for px in png.reshape(-1, 3)[::97]}) > 20  # drawn, not blank


def test_without_matplotlib_is_exit_3_with_the_install_hint(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib raises
    assert main([str(DATA / "corner.mcap"), "--out", str(tmp_path / "f.png")]) == 3
    err = capsys.readouterr().err
    assert err.startswith("redline-plot-flight: error: ")
    assert err.endswith("; pip install 'redline[plots]'\n")
    assert not (tmp_path / "f.png").exists()
