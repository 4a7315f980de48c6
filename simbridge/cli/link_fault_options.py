"""The link-fault options, shared by ``simbridge proxy`` (``--loss``...) and ``simbridge serve``
(the same options prefixed, ``--link-loss``...): each is checked as
:class:`~simbridge.faults.link_faults.LinkFaults` checks it, so a bad value is a usage error."""

from __future__ import annotations

import argparse
from collections.abc import Callable

from simbridge.cli.options import ArgumentGroup
from simbridge.faults.link_faults import LinkFaults, LinkFaultsError, Outage


def _fault_arg(name: str) -> Callable[[str], float]:
    """An argparse type for the LinkFaults field ``name``, checked as LinkFaults checks it."""
    def parse(text: str) -> float:
        try:
            value = float(text)
            LinkFaults(**{name: value})  # type: ignore[arg-type]
        except (ValueError, LinkFaultsError) as exc:
            raise argparse.ArgumentTypeError(str(exc)) from exc
        return value
    parse.__name__ = name  # argparse names the type in "invalid <name> value"
    return parse


def outage_arg(text: str) -> Outage:
    """An argparse type: ``START:DURATION`` in seconds."""
    try:
        start, duration = (float(v) for v in text.split(":"))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not START:DURATION in seconds, e.g. 12:3") from exc
    try:
        return Outage(start, duration)
    except LinkFaultsError as exc:
        raise argparse.ArgumentTypeError(f"{text!r}: {exc}") from exc


# option (after the prefix), LinkFaults field, metavar, help
_OPTIONS = (
    ("loss", "loss_pct", "PCT", "share of packets lost, 0..100"),
    ("burst", "burst_packets", "PACKETS", "mean length of a loss burst, >= 1 (Gilbert model; "
     "default: every packet lost independently)%(default).0s"),
    ("delay", "delay_ms", "MS", "one-way delay, milliseconds"),
    ("jitter", "jitter_ms", "MS", "delay spread: uniform in delay +- jitter (order kept)"),
    ("duplicate", "duplicate_pct", "PCT", "share of packets delivered twice"),
    ("reorder", "reorder_pct", "PCT", "share of packets delivered after the next one"),
    ("corrupt", "corrupt_pct", "PCT", "share of packets with one byte flipped (their CRC fails)"),
)


def add_link_fault_arguments(group: ArgumentGroup, prefix: str, started: str) -> None:
    """--{prefix}loss ... --{prefix}outage; ``started`` names what outages count from."""
    for option, name, metavar, text in _OPTIONS:
        group.add_argument(f"--{prefix}{option}", metavar=metavar, type=_fault_arg(name),
                           default=getattr(LinkFaults, name), help=text)
    group.add_argument(f"--{prefix}outage", metavar="START:S", type=outage_arg, action="append",
                       default=[], help=f"no traffic either way for S seconds from START seconds "
                       f"after {started}; repeatable%(default).0s")


def link_faults_from(args: argparse.Namespace, prefix: str) -> LinkFaults:
    """The LinkFaults the options ask for (LinkFaultsError for a combination out of range)."""
    dest = prefix.replace("-", "_")
    values = {name: getattr(args, dest + option) for option, name, _, _ in _OPTIONS}
    return LinkFaults(**values, outages=tuple(getattr(args, dest + "outage")))
