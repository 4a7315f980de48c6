"""The fast tier's promise, enforced: a test not marked ``realtime`` opens no socket, starts no
process and waits on no wall clock.

While :func:`guard` is active, creating, binding or connecting a socket, starting a process
(``subprocess``, ``os.fork``, ``os.posix_spawn``, ``os.exec*``, ``os.system``), ``time.sleep``
with a positive duration and ``threading.Event.wait`` with a positive timeout on an unset
event raise :class:`WallClockOrSocketError` naming the test. Sockets and processes are caught
with an audit hook (every way Python opens them passes one), sleeps by patching the functions
(so a ``time.sleep`` bound before the test, as a default argument, goes unseen; so do sockets
opened in C, as OpenCV's FFmpeg does for a URL). Threads that were running before the test
began (left over from an earlier realtime test) are not watched.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

REALTIME = "realtime"
_AUDITED = {
    "socket.__new__": "opened a socket",
    "socket.bind": "bound a socket",
    "socket.connect": "connected a socket",
    "subprocess.Popen": "started a process",
    "os.fork": "forked a process",
    "os.forkpty": "forked a process",
    "os.posix_spawn": "started a process",
    "os.spawn": "started a process",
    "os.exec": "replaced the process",
    "os.system": "started a process",
}


class WallClockOrSocketError(RuntimeError):
    """A test outside the realtime tier touched a socket, a process or the wall clock."""


class _Watch:
    """Which test is watched now, its threads, and what it did."""

    def __init__(self) -> None:
        self.test: str | None = None
        self.ignored: set[int] = set()  # thread idents alive before the test began
        self.violations: list[str] = []

    def check(self, what: str) -> None:
        test = self.test
        if test is None or threading.get_ident() in self.ignored:
            return
        message = (f"{test} {what}, but it is not marked @pytest.mark.{REALTIME}: the fast tier "
                   "(pytest -m 'not realtime') opens no socket, starts no process and waits on "
                   "no wall clock. Mark the test realtime, or give it a fake.")
        self.violations.append(message)
        raise WallClockOrSocketError(message)


_WATCH = _Watch()
_ORIGINAL_SLEEP, _ORIGINAL_WAIT = time.sleep, threading.Event.wait
_hook_installed = False


def _audit(event: str, args: tuple[Any, ...]) -> None:
    what = _AUDITED.get(event)
    if what is not None and _WATCH.test is not None:
        _WATCH.check(f"{what} ({event}{_brief(args)})")


def _brief(args: tuple[Any, ...]) -> str:
    shown = [a for a in args if isinstance(a, str | int | tuple | list | bytes)]
    return f" {shown!r}" if shown else ""


def _guarded_sleep(original: Callable[[float], None]) -> Callable[[float], None]:
    def sleep(seconds: float) -> None:
        if seconds > 0:
            _WATCH.check(f"called time.sleep({seconds!r})")
        original(seconds)
    return sleep


def _guarded_wait(original: Callable[..., bool]) -> Callable[..., bool]:
    def wait(self: threading.Event, timeout: float | None = None) -> bool:
        if timeout is not None and timeout > 0 and not self.is_set():
            _WATCH.check(f"waited {timeout!r} s on a threading.Event")
        return original(self, timeout)
    return wait


@contextmanager
def guard(test: str) -> Iterator[list[str]]:
    """Watch ``test`` (a test id) until the block ends; yields the list of its violations.
    Nested, the inner block watches alone and the outer one resumes after it."""
    global _hook_installed
    if not _hook_installed:  # audit hooks cannot be removed: one, idle between tests
        sys.addaudithook(_audit)
        _hook_installed = True
    outer = (_WATCH.test, _WATCH.ignored, _WATCH.violations, time.sleep, threading.Event.wait)
    _WATCH.ignored = {t.ident for t in threading.enumerate() if t.ident is not None}
    _WATCH.ignored.discard(threading.get_ident())
    _WATCH.violations = []
    time.sleep = _guarded_sleep(_ORIGINAL_SLEEP)  # type: ignore[assignment]
    threading.Event.wait = _guarded_wait(_ORIGINAL_WAIT)  # type: ignore[method-assign]
    _WATCH.test = test
    try:
        yield _WATCH.violations
    finally:
        (_WATCH.test, _WATCH.ignored, _WATCH.violations, time.sleep,
         threading.Event.wait) = outer  # type: ignore[method-assign]
