"""How a tool ends: what it made on stdout and exit 0, or an expected failure as
``PROG: error: MESSAGE`` on stderr and that failure's exit code."""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass


@dataclass(frozen=True)
class Failure:
    """Errors a tool expects, the exit code they give, and a hint printed after the message."""

    errors: tuple[type[Exception], ...]
    code: int
    hint: str = ""


def report(prog: str, make: Callable[[], object], *failures: Failure) -> int:
    """Print what ``make`` returns and give 0; an error of ``failures`` gives its code."""
    try:
        made = make()
    except tuple(e for f in failures for e in f.errors) as exc:
        failure = next(f for f in failures if isinstance(exc, f.errors))
        print(f"{prog}: error: {exc}{failure.hint}", file=sys.stderr)
        return failure.code
    print(made)
    return 0
