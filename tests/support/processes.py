"""Child processes of a realtime test: each logs to a file in the test's folder; all are stopped
at the end, in order."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from contextlib import ExitStack
from pathlib import Path

import pytest

PYTHON = sys.executable
REPO = Path(__file__).resolve().parents[2]


def tail(path: Path, lines: int = 40) -> str:
    """The last ``lines`` of a log file, or "(no log)"."""
    try:
        return "\n".join(path.read_text(errors="replace").splitlines()[-lines:])
    except FileNotFoundError:
        return "(no log)"


class Children:
    """Starts the children of one test in ``folder``, with this checkout first on PYTHONPATH."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.procs: list[subprocess.Popen[bytes]] = []  # stopped in this order
        self.env = {**os.environ, "PYTHONUNBUFFERED": "1",
                    "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])}

    def start(self, cmd: list[str], log: Path, stderr: Path | None = None,
              stop_first: bool = False) -> subprocess.Popen[bytes]:
        """Start ``cmd`` with its output in ``log`` (its stderr in ``stderr`` if given);
        ``stop_first``: stop it before the children started so far."""
        with ExitStack() as files:
            out = files.enter_context(log.open("wb"))
            err = files.enter_context(stderr.open("wb")) if stderr else subprocess.STDOUT
            proc = subprocess.Popen(cmd, stdout=out, stderr=err, env=self.env, cwd=self.folder)
        self.procs.insert(0 if stop_first else len(self.procs), proc)
        return proc

    def stop_all(self, grace_s: float = 3.0) -> None:
        """SIGTERM each child still running; SIGKILL it after ``grace_s``."""
        for proc in self.procs:
            if proc.poll() is None:
                proc.terminate()
                try:
                    proc.wait(timeout=grace_s)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()


def wait_for_line(path: Path, text: str, proc: subprocess.Popen[bytes],
                  timeout_s: float = 30.0) -> None:
    """Block until ``text`` appears in the log file ``path`` (fails if the process exits)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if path.exists() and text in path.read_text(errors="replace"):
            return
        if proc.poll() is not None:
            pytest.fail(f"process exited ({proc.returncode}) before {text!r}:\n{tail(path)}")
        time.sleep(0.05)
    pytest.fail(f"{text!r} not logged within {timeout_s} s:\n{tail(path)}")


class Serve:
    """Starts ``python -m simbridge serve ARGS`` children, each logging to the test's folder
    as ``simbridge-N.log``."""

    def __init__(self, folder: Path) -> None:
        self.children = Children(folder)

    def start(self, *args: str) -> subprocess.Popen[bytes]:
        log = self.children.folder / f"simbridge-{len(self.children.procs)}.log"
        return self.children.start([PYTHON, "-m", "simbridge", "serve", *args], log)
