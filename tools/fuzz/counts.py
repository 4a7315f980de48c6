"""What one fuzz target did: inputs sent, how each ended, and the failures that must stay 0."""

from __future__ import annotations

import re
import sys
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TypeVar

T = TypeVar("T")


@dataclass
class Counts:
    """Tallies of one target; ``crashes``, ``hangs`` and ``non_finite`` must end at zero."""

    target: str
    sent: Counter[str] = field(default_factory=Counter)  # inputs by kind
    dropped: Counter[str] = field(default_factory=Counter)  # refused or dropped, by why
    errors: Counter[str] = field(default_factory=Counter)  # clear errors (exit 2, exceptions)
    crashes: Counter[str] = field(default_factory=Counter)  # tracebacks, dead threads
    hangs: Counter[str] = field(default_factory=Counter)  # a timeout ran out
    non_finite: Counter[str] = field(default_factory=Counter)  # non-finite values acted on
    seen: Counter[str] = field(default_factory=Counter)  # what the observer saw (setpoints ...)
    notes: list[str] = field(default_factory=list)  # one-off facts (the longest gap ...)

    @property
    def failed(self) -> bool:
        return bool(self.crashes or self.hangs or self.non_finite)

    def report(self) -> str:
        lines = [f"{self.target}: sent {sum(self.sent.values())} "
                 f"({_items(self.sent)}); crashes {sum(self.crashes.values())}, hangs "
                 f"{sum(self.hangs.values())}, non-finite acted on "
                 f"{sum(self.non_finite.values())}"]
        for name in ("seen", "dropped", "errors", "crashes", "hangs", "non_finite"):
            tally: Counter[str] = getattr(self, name)
            for why, n in tally.most_common():
                lines.append(f"  {name.replace('_', '-')}: {n:>7}  {why}")
        lines += [f"  note: {note}" for note in self.notes]
        return "\n".join(lines)


def _items(tally: Counter[str]) -> str:
    return ", ".join(f"{n} {kind}" for kind, n in tally.items())


def reason(text: str, width: int = 90) -> str:
    """A log line or message made a tally key: paths, lists and numbers replaced (PATH, [...],
    N), cut to ``width``."""
    text = re.sub(r"\[[^]]*\]", "[...]", re.sub(r"/[^\s:'\"]+", "PATH", text.strip()))
    return re.sub(r"0x[0-9a-fA-F]+|-?\d+(\.\d+)?(e[-+]?\d+)?", "N", text)[:width]


class Progress:
    """A progress line on stderr at most every ``period_s``."""

    def __init__(self, target: str, total: int, period_s: float = 2.0) -> None:
        self.target, self.total, self.period_s = target, total, period_s
        self._next_s = time.monotonic() + period_s

    def __call__(self, done: int) -> None:
        now = time.monotonic()
        if now >= self._next_s or done == self.total:
            self._next_s = now + self.period_s
            print(f"{self.target}: {done}/{self.total}", file=sys.stderr, flush=True)


def judge(counts: Counts, what: str, call: Callable[[], T],
          documented: tuple[type[Exception], ...], limit_s: float) -> T | None:
    """One input: ``call()``'s result; a ``documented`` error counted as an error (None), any
    other as a crash (None), and a call over ``limit_s`` as a hang."""
    start = time.monotonic()
    try:
        return call()
    except documented as exc:
        counts.errors[f"{what}: {type(exc).__name__}: {reason(str(exc), 70)}"] += 1
    except Exception as exc:  # a finding: an error the part does not document
        counts.crashes[f"{what}: {type(exc).__name__}: {reason(str(exc))}"] += 1
    finally:
        if time.monotonic() - start > limit_s:
            counts.hangs[f"{what}: over {limit_s:g} s"] += 1
    return None
