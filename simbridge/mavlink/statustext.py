"""STATUSTEXT going out: the persona's queue of human messages, each text at most once a second
unless repeated on purpose, long texts in chunks."""

from __future__ import annotations

from simbridge.autopilot.modes import Severity
from simbridge.mavlink import messages
from simbridge.mavlink.messages import Message

STATUSTEXT_REPEAT_S = 1.0  # the same warning (e.g. a wrong frame at 20 Hz) at most this often


class StatusTextQueue:
    """STATUSTEXT messages waiting to be broadcast, oldest first."""

    def __init__(self) -> None:
        self._queued: list[Message] = []
        self._said: dict[str, float] = {}
        self._text_id = 0

    def say(self, t_s: float, severity: Severity | int, text: str, repeat: bool = False) -> None:
        """Queue ``text`` (the same text at most once a second unless ``repeat``)."""
        last = self._said.get(text)
        if not repeat and last is not None and t_s - last < STATUSTEXT_REPEAT_S:
            return
        self._said[text] = t_s
        if len(self._said) > 256:  # forget texts not said within the repeat window
            self._said = {k: v for k, v in self._said.items() if t_s - v < STATUSTEXT_REPEAT_S}
        self._text_id = self._text_id % 65535 + 1
        self._queued.extend(messages.statustext_chunks(int(severity), text, self._text_id))

    def pop(self) -> list[Message]:
        out, self._queued = self._queued, []
        return out
