"""The live views of ``companion run``: its options (``--view``, ``--foxglove``) and the servers
they open on one :class:`~companion.view.live.LiveFeed`."""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field
from typing import Protocol

from companion.view.live import LiveFeed

DEFAULT_VIEW_PORT = 8080


class ViewError(RuntimeError):
    """A live view cannot be opened (address in use, the SDK missing); the message says why."""


class _Closable(Protocol):
    @property
    def url(self) -> str: ...

    def close(self) -> None: ...


def _address(text: str) -> tuple[str, int]:
    from companion.view.server import parse_address

    try:
        return parse_address(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_view_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--view", type=_address, metavar="[HOST:]PORT",
                   help="serve the live view (camera with the IPS overlay and mask, mission "
                        "state, setpoint and position, the path, frame rate and latency) to a "
                        f"browser at http://HOST:PORT/ (HOST default 127.0.0.1; e.g. "
                        f"--view {DEFAULT_VIEW_PORT}, --view 0.0.0.0:{DEFAULT_VIEW_PORT} for "
                        "other machines: warns)")
    p.add_argument("--foxglove", type=int, nargs="?", const=8765, metavar="PORT",
                   help="publish the flight log's channels live to the Foxglove app "
                        "(ws://127.0.0.1:PORT, default 8765; needs pip install "
                        "'redline[foxglove]')")


@dataclass
class LiveViews:
    """The feed the flight publishes into and the servers that read it."""

    feed: LiveFeed
    servers: list[_Closable] = field(default_factory=list)

    @property
    def urls(self) -> list[str]:
        return [s.url for s in self.servers]

    def close(self) -> None:
        for server in reversed(self.servers):
            server.close()
        self.servers.clear()


def open_live_views(view: tuple[str, int] | None, foxglove_port: int | None
                    ) -> LiveViews | None:
    """The views asked for, started; None if none was."""
    if view is None and foxglove_port is None:
        return None
    views = LiveViews(LiveFeed())
    try:
        if view is not None:
            from companion.view.server import ViewServer

            try:
                views.servers.append(ViewServer(views.feed, *view).start())
            except OSError as exc:
                raise ViewError(f"--view {view[0]}:{view[1]}: {exc.strerror or exc}") from None
        if foxglove_port is not None:
            from companion.view.foxglove import FoxgloveLive, FoxgloveMissingError

            try:
                views.servers.append(FoxgloveLive(views.feed, port=foxglove_port).start())
            except FoxgloveMissingError as exc:
                raise ViewError(str(exc)) from None
            except Exception as exc:  # the SDK's own error type for a port in use
                raise ViewError(f"--foxglove {foxglove_port}: {exc}") from None
    except ViewError:
        views.close()
        raise
    return views
