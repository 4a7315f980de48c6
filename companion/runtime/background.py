"""A blocking link command on a thread of its own, so the flight loop keeps its pace while the
command waits for the autopilot (its ACK, and the heartbeat that shows a mode: up to a second on
PX4, docs/mavlink.md, 'Waiting for the estimator')."""

from __future__ import annotations

import threading
from collections.abc import Callable


class BackgroundCommand:
    """Runs ``action`` once, at once; :meth:`done` polls, :meth:`result` raises what it raised."""

    def __init__(self, name: str, action: Callable[[], None]) -> None:
        self._action = action
        self._error: Exception | None = None
        self._done = threading.Event()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        try:
            self._action()
        except Exception as exc:  # handed to the loop thread by result()
            self._error = exc
        finally:
            self._done.set()

    def done(self) -> bool:
        return self._done.is_set()

    def result(self) -> None:
        """Once :meth:`done`: return, or raise the command's exception."""
        self._thread.join()
        if self._error is not None:
            raise self._error
