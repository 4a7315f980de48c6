"""A headless Chromium driven over the DevTools protocol: open a page, read its text, save a
screenshot. What the live view's test and its README screenshot use.

    redline-view-screenshot URL --out view.png [--wait 5]

Chromium comes from the system's packages (Debian: ``apt-get install chromium``); the
protocol is spoken over a WebSocket with the ``websockets`` package (the ``dev`` extra).
"""

from __future__ import annotations

import argparse
import base64
import itertools
import json
import shutil
import subprocess
import tempfile
import time
import urllib.request
from pathlib import Path
from types import TracebackType
from typing import Any

BROWSERS = ("chromium", "chromium-browser", "google-chrome")


class BrowserError(RuntimeError):
    """Chromium is missing, did not start, or the page did not answer."""


def find_chromium() -> str | None:
    """The path of a Chromium-like browser on PATH, or None."""
    return next((p for p in map(shutil.which, BROWSERS) if p), None)


class HeadlessPage:
    """One page of a headless Chromium started for it; a context manager."""

    def __init__(self, url: str, width: int = 1000, height: int = 880,
                 start_timeout_s: float = 30.0) -> None:
        from websockets.sync.client import connect

        browser = find_chromium()
        if browser is None:
            raise BrowserError(f"no Chromium found (tried {', '.join(BROWSERS)}): "
                               "apt-get install chromium")
        self._profile = tempfile.TemporaryDirectory(prefix="redline-chromium-")
        self._proc = subprocess.Popen(
            [browser, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
             "--disable-extensions", "--remote-debugging-port=0",
             f"--user-data-dir={self._profile.name}", f"--window-size={width},{height}", url],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        self._ids = itertools.count(1)
        try:
            port = self._devtools_port(start_timeout_s)
            ws_url = self._page_socket(port, start_timeout_s)
            self._ws = connect(ws_url, max_size=64 << 20, open_timeout=start_timeout_s,
                               legacy=True)
            self.call("Emulation.setDeviceMetricsOverride", width=width, height=height,
                      deviceScaleFactor=1, mobile=False)
            self._wait_loaded(url, start_timeout_s)
        except BaseException:
            self.close()
            raise

    def _devtools_port(self, timeout_s: float) -> int:
        marker = Path(self._profile.name) / "DevToolsActivePort"
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self._proc.poll() is not None:
                raise BrowserError(f"Chromium exited with {self._proc.returncode}")
            if marker.exists() and marker.read_text().strip():
                return int(marker.read_text().split()[0])
            time.sleep(0.1)
        raise BrowserError(f"Chromium's DevTools did not start within {timeout_s:.0f} s")

    def _page_socket(self, port: int, timeout_s: float) -> str:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=5) as r:
                pages = [t for t in json.load(r) if t.get("type") == "page"]
            if pages:
                return str(pages[0]["webSocketDebuggerUrl"])
            time.sleep(0.1)
        raise BrowserError("Chromium opened no page")

    def _wait_loaded(self, url: str, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.evaluate("location.href + ' ' + document.readyState") == f"{url} complete":
                return
            time.sleep(0.1)
        raise BrowserError(f"{url} did not load within {timeout_s:.0f} s")

    def call(self, method: str, **params: Any) -> dict[str, Any]:
        """One DevTools command; its result (events in between are skipped)."""
        ident = next(self._ids)
        self._ws.send(json.dumps({"id": ident, "method": method, "params": params}))
        while True:
            reply = json.loads(self._ws.recv(timeout=30))
            if reply.get("id") == ident:
                if "error" in reply:
                    raise BrowserError(f"{method}: {reply['error']}")
                return dict(reply.get("result", {}))

    def evaluate(self, expression: str) -> Any:
        """The value of a JavaScript expression in the page."""
        result = self.call("Runtime.evaluate", expression=expression, returnByValue=True)
        if "exceptionDetails" in result:
            raise BrowserError(f"{expression}: {result['exceptionDetails']}")
        return result["result"].get("value")

    def screenshot(self, path: Path) -> Path:
        data = self.call("Page.captureScreenshot", format="png")["data"]
        path.write_bytes(base64.b64decode(data))
        return path

    def close(self) -> None:
        if getattr(self, "_ws", None) is not None:
            self._ws.close()
        if self._proc.poll() is None:
            self._proc.terminate()
            try:
                self._proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait()
        self._profile.cleanup()

    def __enter__(self) -> HeadlessPage:
        return self

    def __exit__(self, kind: type[BaseException] | None, error: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="redline-view-screenshot",
                                 description=(__doc__ or "").split("\n\n")[0])
    ap.add_argument("url", help="the page, e.g. the live view's http://127.0.0.1:8080/")
    ap.add_argument("--out", type=Path, required=True, help="the PNG to write")
    ap.add_argument("--wait", type=float, default=5.0,
                    help="seconds the page runs before the screenshot (default: %(default)s)")
    args = ap.parse_args(argv)
    try:
        with HeadlessPage(args.url) as page:
            time.sleep(args.wait)
            page.screenshot(args.out)
    except (BrowserError, OSError) as exc:
        print(f"redline-view-screenshot: error: {exc}")
        return 1
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
