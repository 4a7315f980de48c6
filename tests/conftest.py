"""Fixtures for every test: the fast tier's guard."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from companion.flightlog import recording
from tests.support.fast_tier import REALTIME, guard


@pytest.fixture(autouse=True)
def _fast_tier_guard(request: pytest.FixtureRequest,
                     monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """Tests not marked realtime may not open sockets, start processes or sleep on the wall
    clock (see tests/support/fast_tier.py); a violation caught and swallowed still fails.

    A flight log records the git commit by running ``git describe`` (a process, waited for on
    the wall clock): fast tests record "unknown" instead.
    """
    if request.node.get_closest_marker(REALTIME) is not None:
        yield
        return
    monkeypatch.setattr(recording, "_git_commit", lambda: "unknown")
    with guard(request.node.nodeid) as violations:
        yield
    if violations:
        pytest.fail("\n".join(dict.fromkeys(violations)), pytrace=False)
