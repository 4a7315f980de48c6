"""redline-view-screenshot: a headless Chromium's picture of a live view."""

from __future__ import annotations

from pathlib import Path

import cv2
import pytest

from companion.view.live import LiveFeed
from companion.view.server import ViewServer
from redline_tools.view_screenshot import find_chromium, main


@pytest.mark.realtime
@pytest.mark.skipif(find_chromium() is None, reason="no Chromium (apt-get install chromium)")
def test_writes_a_png_of_the_page(tmp_path: Path) -> None:
    server = ViewServer(LiveFeed()).start()  # a free port; no flight: the page waits
    try:
        out = tmp_path / "view.png"
        assert main([server.url, "--out", str(out), "--wait", "0.5"]) == 0
    finally:
        server.close()
    image = cv2.imread(str(out))
    assert image.shape == (880, 1000, 3)
    assert image[20, 20].tolist() != image[600, 500].tolist()  # header and page differ
