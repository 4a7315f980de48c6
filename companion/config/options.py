"""The command line's configuration options: ``--preset``, ``--config FILE``, ``--set KEY=VALUE``
and the shorthands (``--connect``, ``--max-time``, ...) that each set one key.

Precedence, lowest first: the preset (``--preset``, else the file's ``preset`` key, else the
default preset; replay: the recorded parameters), the file, the shorthands, the ``--set``s in
their order. docs/design.md, 'The configuration file'.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from companion.adapters.connection import ConnectionStringError, parse_connection
from companion.adapters.links import DRIVERS
from companion.config.model import FOLLOWS, CompanionConfig, config_for, value_at
from companion.config.resolve import Assignment, ConfigError, parse_set, resolve
from companion.config.toml_file import read_config_file
from companion.core.params import DEFAULT_PRESET, PRESETS, ParamError, PilotParams, paper_alpha


def _positive(text: str) -> float:
    value = float(text)
    if not (value > 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return value


def _connection(text: str) -> str:
    """An argparse type: a connection string (a serial port is looked for only by ``run``)."""
    try:
        parse_connection(text)
    except ConnectionStringError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


@dataclass(frozen=True)
class Shorthand:
    """An option that sets one key (applied after the file, before the ``--set``s)."""

    flag: str
    key: str
    metavar: str | None
    help: str
    type: Callable[[str], Any] = str
    choices: tuple[str, ...] | None = None
    convert: Callable[[Any], Any] | None = None  # the option's value to the key's
    switch: bool = False  # a flag without a value: sets the key to true


SHORTHANDS = (
    Shorthand("--connect", "link.connect", "CONN",
              "MAVLink connection string of the autopilot (pymavlink forms; see below)",
              _connection),
    Shorthand("--camera", "link.camera", "SRC",
              "device index or /dev/videoN, stream URL or video file; none (the default): "
              "the stream the vehicle's MAVLink camera advertises"),
    Shorthand("--driver", "link.driver", None, "vehicle link library", choices=DRIVERS),
    Shorthand("--alpha", "planner.alpha_m_per_px", "A",
              "the paper's alpha (e.g. 0.05) instead of the preset's", _positive,
              convert=paper_alpha),
    Shorthand("--takeoff-alt", "runtime.takeoff_altitude_m", "M", "take-off altitude in metres",
              _positive),
    Shorthand("--on-interrupt", "runtime.on_interrupt", None,
              "on Ctrl-C (or SIGTERM): land, or leave the vehicle in the autopilot's hold mode "
              "(PX4 AUTO.LOITER, ArduPilot LOITER) and exit", choices=("land", "hold")),
    Shorthand("--setpoint-rate", "runtime.setpoint_rate_hz", "HZ",
              "position setpoint stream rate; >= 20 Hz recommended, PX4 refuses OFFBOARD below "
              "2 Hz", _positive),
    Shorthand("--max-time", "runtime.max_time_s", "S",
              "land and give up after this long in the air", _positive),
    Shorthand("--connect-timeout", "runtime.connect_timeout_s", "S",
              "wait this long for the autopilot's heartbeat", _positive),
    Shorthand("--precision-landing", "runtime.precision_landing", None,
              "send the marker as LANDING_TARGET once found and, centred over it, hand the "
              "descent to the autopilot's precision landing (PX4 AUTO.PRECLAND; ArduPilot LAND "
              "with PLND_ENABLED 1, PLND_TYPE 1); the companion's own landing otherwise",
              switch=True),
    Shorthand("--ready-timeout", "runtime.ready_timeout_s", "S",
              "wait this long for the autopilot's position estimate, attitude and home, saying "
              "what is missing as it changes", _positive),
)


def _dest(s: Shorthand) -> str:
    return s.flag.lstrip("-").replace("-", "_")


def add_config_arguments(p: argparse.ArgumentParser, preset_help: str) -> None:
    """``--preset``, ``--config`` and ``--set``."""
    p.add_argument("--preset", choices=sorted(PRESETS), help=preset_help)
    p.add_argument("--config", type=Path, metavar="FILE.toml",
                   help="parameters from this TOML file (`companion config` prints one), on "
                        "top of the preset; options and --set apply on top of it")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", dest="assignments",
                   help="change one parameter (last, after the file and options), e.g. "
                        "ips.threshold=120, runtime.max_time_s=60, mission.hover_band_m=0.9,1.3; "
                        "repeatable")


def add_shorthand_arguments(p: argparse.ArgumentParser) -> None:
    """The options of :data:`SHORTHANDS`; the help names each one's key and default."""
    defaults = config_for(DEFAULT_PRESET)
    for s in SHORTHANDS:
        default = (f"unset: follows {FOLLOWS[s.key]}" if s.key in FOLLOWS
                   else f"default {value_at(defaults, s.key)}")
        if s.switch:
            p.add_argument(s.flag, action="store_true", default=None,
                           help=f"{s.help} [{s.key}; {default}]")
        else:
            p.add_argument(s.flag, type=s.type, choices=s.choices, metavar=s.metavar,
                           help=f"{s.help} [{s.key}; {default}]")


def shorthand_assignments(args: argparse.Namespace) -> list[Assignment]:
    out = []
    for s in SHORTHANDS:
        value = getattr(args, _dest(s), None)
        if value is None:
            continue
        try:
            out.append(Assignment(s.key, s.convert(value) if s.convert else value, s.flag))
        except ParamError as exc:
            raise ConfigError(f"{s.flag}: {exc}") from None
    return out


def config_from_args(args: argparse.Namespace, recorded: PilotParams | None = None
                     ) -> tuple[CompanionConfig, str | None]:
    """The effective configuration of ``args`` and the preset under it (None: ``recorded``,
    the parameters of a replayed flight, without a preset)."""
    file = read_config_file(args.config) if args.config else None
    name = args.preset or (file.preset if file else None)
    if name is None and recorded is None:
        name = DEFAULT_PRESET
    if name is not None:
        base = config_for(name)
    else:
        assert recorded is not None
        base = CompanionConfig(pilot=recorded)
    assignments = [*(file.assignments if file else ()), *shorthand_assignments(args),
                   *(parse_set(text) for text in args.assignments or ())]
    return resolve(base, assignments), name
