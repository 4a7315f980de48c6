"""The ``simbridge`` command line: which subcommand runs, and with which options."""

from __future__ import annotations

import pytest

from simbridge.cli.main import build_parser, with_command


def parse(*argv: str) -> dict[str, object]:
    return vars(build_parser().parse_args(with_command(list(argv))))


def test_no_command_is_serve() -> None:
    assert parse()["command"] == "serve"
    assert parse("--persona", "ardupilot")["persona"] == "ardupilot"


def test_a_command_name_as_an_options_value_is_serves_option() -> None:
    args = parse("--track", "fly")
    assert args["command"] == "serve" and args["track"] == "fly"
    args = parse("-v", "--track", "camera", "--no-video")
    assert args["command"] == "serve" and args["track"] == "camera" and args["verbose"]


@pytest.mark.parametrize("command", ["serve", "fly", "camera"])
def test_each_command_parses_with_its_options(command: str) -> None:
    extra = ["--follow", "tcp:127.0.0.1:5762"] if command == "camera" else []
    args = parse(command, "--track", "fly", *extra)
    assert args["command"] == command and args["track"] == "fly" and not args["verbose"]
    args = parse("-v", command, *extra)
    assert args["command"] == command and args["verbose"]


def test_fly_keeps_its_own_options() -> None:
    args = parse("fly", "--preset", "paper", "--alpha", "0.04", "--json")
    assert (args["preset"], args["alpha"], args["json"]) == ("paper", 0.04, True)


@pytest.mark.parametrize("flag", ["-h", "--help", "--version"])
def test_help_and_version_are_the_top_level_ones(flag: str, capsys: pytest.CaptureFixture[str]
                                                 ) -> None:
    with pytest.raises(SystemExit) as exit_:
        parse(flag)
    assert exit_.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("simbridge ") if flag == "--version" else "COMMAND" in out
