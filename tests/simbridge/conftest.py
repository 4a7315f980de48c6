"""Shared fixture: simbridge serve in its own process, on free ports, always stopped."""

from __future__ import annotations

import socket
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest


def free_port(kind: int = socket.SOCK_DGRAM) -> int:
    """A port on 127.0.0.1 that nothing listens on now."""
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Serve:
    """Starts `python -m simbridge serve ARGS` children, each logging to the test's tmp dir."""

    def __init__(self, tmp_path: Path) -> None:
        self._tmp = tmp_path
        self.procs: list[subprocess.Popen[bytes]] = []

    free_port = staticmethod(free_port)

    def start(self, *args: str) -> subprocess.Popen[bytes]:
        with open(self._tmp / f"simbridge-{len(self.procs)}.log", "w") as log:  # child keeps it
            proc = subprocess.Popen([sys.executable, "-m", "simbridge", "serve", *args],
                                    stdout=subprocess.DEVNULL, stderr=log)
        self.procs.append(proc)
        return proc

    def stop_all(self) -> None:
        for proc in self.procs:
            if proc.poll() is None:
                proc.terminate()
                try:
                    proc.wait(5)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()


@pytest.fixture
def serve(tmp_path: Path) -> Iterator[Serve]:
    """simbridge processes for one test; all stopped and their logs printed at teardown."""
    s = Serve(tmp_path)
    try:
        yield s
    finally:
        s.stop_all()
    for path in sorted(tmp_path.glob("simbridge-*.log")):
        print(f"{path.name}:\n" + path.read_text()[-4000:])
