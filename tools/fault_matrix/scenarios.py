"""The fault matrix's scenarios: each fault of ``simbridge serve`` at a few severities.

Fault times count from the vehicle's arming (camera and autopilot faults) or from serve's start
(link outages); on the default track the vehicle follows the line from about 5 s to 40 s after
arming, so faults at 12 s hit it mid-line.
"""

from __future__ import annotations

import fnmatch
from dataclasses import dataclass


@dataclass(frozen=True)
class Scenario:
    """One flight of the matrix: ``serve_args`` added to ``simbridge serve``."""

    name: str  # family/fault-severity, e.g. "camera/freeze-5s"
    serve_args: tuple[str, ...] = ()
    personas: tuple[str, ...] = ("px4",)  # which autopilots it is flown with
    fast: bool = False  # ends within seconds of the start: cheap enough for the test suite

    @property
    def family(self) -> str:
        return self.name.partition("/")[0]


BOTH = ("px4", "ardupilot")
MID = "12"  # seconds after arming: mid-line on the default track


def _camera(kind: str, duration: str, value: str | None = None, label: str = "") -> Scenario:
    spec = f"{kind}:{MID}:{duration}" + (f":{value}" if value is not None else "")
    return Scenario(f"camera/{kind}-{label or duration + 's'}", ("--camera-fault", spec))


def _autopilot(kind: str, value: str | None, label: str, personas: tuple[str, ...] = BOTH
               ) -> Scenario:
    spec = f"{kind}:{MID}" + (f":{value}" if value is not None else "")
    return Scenario(f"autopilot/{kind}-{label}", ("--autopilot-fault", spec), personas)


def _link(label: str, *args: str, personas: tuple[str, ...] = ("px4",)) -> Scenario:
    return Scenario(f"link/{label}", args, personas)


SCENARIOS: tuple[Scenario, ...] = (
    Scenario("none/baseline", (), BOTH),
    _link("loss-10", "--link-loss", "10"),
    _link("loss-30-delay-40+-30", "--link-loss", "30", "--link-delay", "40", "--link-jitter",
          "30", personas=BOTH),
    _link("loss-50", "--link-loss", "50"),
    _link("burst-30x5", "--link-loss", "30", "--link-burst", "5"),
    _link("delay-200+-100", "--link-delay", "200", "--link-jitter", "100"),
    _link("duplicate-5-reorder-5", "--link-duplicate", "5", "--link-reorder", "5"),
    _link("corrupt-5", "--link-corrupt", "5"),
    _link("outage-0.5s", "--link-outage", "20:0.5"),
    _link("outage-3s", "--link-outage", "20:3", personas=BOTH),
    _camera("freeze", "2"),
    _camera("freeze", "6"),
    _camera("black", "1"),
    _camera("black", "6"),
    _camera("white", "6"),
    _camera("drop", "60", "30", "30pct"),
    _camera("drop", "60", "60", "60pct"),
    _camera("disconnect", "1"),
    _camera("disconnect", "6"),
    _camera("latency", "3", "400", "400ms"),
    Scenario("command/refuse-arm", ("--refuse-command", "arm"), BOTH, fast=True),
    Scenario("command/ignore-arm", ("--ignore-command", "arm"), ("px4",), fast=True),
    Scenario("command/refuse-takeoff", ("--refuse-command", "takeoff"), BOTH, fast=True),
    Scenario("command/ignore-takeoff", ("--ignore-command", "takeoff"), ("px4",), fast=True),
    Scenario("command/refuse-mode", ("--refuse-command", "mode"), BOTH, fast=True),
    Scenario("command/refuse-land", ("--refuse-command", "land"), BOTH),
    _autopilot("mode", "hold", "hold", ("px4",)),
    _autopilot("mode", "loiter", "loiter", ("ardupilot",)),
    _autopilot("mode", "land", "land"),
    _autopilot("estimate-lost", "0.5", "0.5s"),
    _autopilot("estimate-lost", "5", "5s"),
    _autopilot("estimate-jump", "2", "2m"),
    _autopilot("estimate-jump", "20", "20m"),
    _autopilot("low-battery", None, "failsafe"),
    _autopilot("reboot", "3", "3s"),
)


def select(patterns: list[str] | None, fast_only: bool = False) -> list[Scenario]:
    """The scenarios whose names match any of ``patterns`` (shell-style; all if none)."""
    chosen = [s for s in SCENARIOS
              if not patterns or any(fnmatch.fnmatch(s.name, p) for p in patterns)]
    return [s for s in chosen if s.fast or not fast_only]
