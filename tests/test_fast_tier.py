"""The fast tier's guard (tests/support/fast_tier.py): what it stops, what it lets through."""

from __future__ import annotations

import os
import socket
import subprocess
import threading
import time

import pytest

from tests.support.fast_tier import WallClockOrSocketError, guard
from tests.support.processes import PYTHON, REPO

TEST = "tests/demo.py::test_demo"


def test_a_socket_outside_the_realtime_tier_fails_naming_the_test() -> None:
    with guard(TEST) as seen:
        with pytest.raises(WallClockOrSocketError, match=f"{TEST} opened a socket.*realtime"):
            socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # stopped before the system call
        assert len(seen) == 1  # recorded too: caught and swallowed, it still fails the test


@pytest.mark.realtime  # the pair exists before the guard hears of it
def test_a_socket_pair_is_caught_too() -> None:
    with guard(TEST), pytest.raises(WallClockOrSocketError, match="opened a socket"):
        socket.socketpair()


def test_a_process_outside_the_realtime_tier_fails() -> None:
    with guard(TEST), pytest.raises(WallClockOrSocketError, match="started a process"):
        subprocess.run(["true"], check=False)


def test_sleeping_on_the_wall_clock_fails_and_yielding_does_not() -> None:
    with guard(TEST) as seen:
        time.sleep(0)
        with pytest.raises(WallClockOrSocketError, match=r"time\.sleep\(0\.01\)"):
            time.sleep(0.01)
        done = threading.Event()
        done.set()
        assert done.wait(5.0)  # set already: no waiting
        with pytest.raises(WallClockOrSocketError, match=r"waited 0\.01 s on a threading\.Event"):
            threading.Event().wait(0.01)
    assert len(seen) == 2


def test_threads_the_test_starts_are_watched() -> None:
    caught: list[str] = []

    def nap() -> None:
        try:
            time.sleep(0.001)
        except WallClockOrSocketError as exc:
            caught.append(str(exc))

    with guard(TEST) as seen:
        thread = threading.Thread(target=nap)
        thread.start()
        thread.join()
    assert caught and seen == caught


@pytest.mark.realtime  # the older thread really sleeps
def test_threads_older_than_the_test_are_not_watched() -> None:
    go, napped = threading.Event(), threading.Event()

    def nap_later() -> None:
        go.wait()
        time.sleep(0.001)
        napped.set()

    older = threading.Thread(target=nap_later)
    older.start()
    with guard(TEST) as seen:
        go.set()
        older.join()
    assert napped.is_set() and not seen


def test_a_nested_guard_watches_alone_and_the_outer_one_resumes() -> None:
    with guard("outer") as outer:
        with guard(TEST) as inner, pytest.raises(WallClockOrSocketError, match=TEST):
            time.sleep(0.001)
        with pytest.raises(WallClockOrSocketError, match="outer"):
            time.sleep(0.001)
    assert len(inner) == 1 and len(outer) == 1
    time.sleep(0)  # and the real sleep is back


@pytest.mark.realtime
def test_realtime_tests_may_sleep_and_open_sockets() -> None:
    time.sleep(0.001)
    socket.socket().close()


@pytest.mark.realtime  # it starts a process: imports are checked in a fresh interpreter
def test_importing_every_module_and_its_libraries_trips_nothing() -> None:
    """numba (compiling the IPS kernels), OpenCV, pymavlink, MAVSDK, mcap and every module of
    companion and simbridge are imported under the guard."""
    script = """
import importlib, pkgutil, sys
from tests.support.fast_tier import guard
with guard("import check") as seen:
    import cv2, mcap, numba, numpy
    import pymavlink.mavutil
    from pymavlink.dialects.v20 import all, ardupilotmega, common
    try:
        import mavsdk
    except ImportError:
        pass
    for package in ("companion", "simbridge"):
        root = importlib.import_module(package)
        for info in pkgutil.walk_packages(root.__path__, package + "."):
            if not info.name.endswith("__main__"):
                importlib.import_module(info.name)
    from companion.core.ips import ImageProcessor
    from companion.core.params import preset
    ImageProcessor(preset("paper").ips, 160, 120).process(numpy.zeros((120, 160, 3), "uint8"))
sys.exit(1 if seen else 0)
"""
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    done = subprocess.run([PYTHON, "-c", script], cwd=REPO, env=env, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
