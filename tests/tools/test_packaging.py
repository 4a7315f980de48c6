"""The tools install as ``redline-*`` commands of the package redline_tools (tools/)."""

from __future__ import annotations

import importlib
import inspect
import json
import subprocess
import sys
from importlib import metadata
from pathlib import Path
from typing import Any

import pytest

REPO = Path(__file__).resolve().parents[2]
REINSTALL = "the install is stale: pip install -e '.[dev]'"


def _pyproject() -> dict[str, Any]:
    tomllib = pytest.importorskip("tomllib")  # Python 3.11+
    with (REPO / "pyproject.toml").open("rb") as f:
        config: dict[str, Any] = tomllib.load(f)
    return config


def _tool_scripts() -> dict[str, str]:
    scripts: dict[str, str] = _pyproject()["project"]["scripts"]
    return {name: target for name, target in scripts.items() if name.startswith("redline-")}


def test_every_tool_with_a_main_is_a_command() -> None:
    modules = [f"redline_tools.{p.relative_to(REPO / 'tools').with_suffix('').as_posix()}"
               .replace("/", ".") for p in (REPO / "tools").rglob("*.py")
               if p.name != "__init__.py"]
    with_main = {m + ":main" for m in modules if hasattr(importlib.import_module(m), "main")}
    assert set(_tool_scripts().values()) == with_main


def test_the_commands_are_installed_and_load() -> None:
    installed = {ep.name: ep for ep in metadata.entry_points(group="console_scripts")
                 if ep.name.startswith("redline-")}
    scripts = _tool_scripts()
    assert {n: ep.value for n, ep in installed.items()} == scripts, REINSTALL
    for ep in installed.values():
        main = ep.load()
        assert list(inspect.signature(main).parameters) == ["argv"], ep.name


def test_every_package_folder_is_packaged() -> None:
    config = _pyproject()["tool"]["setuptools"]
    mapped = {folder: name for name, folder in config["package-dir"].items()}
    folders = {p.parent.relative_to(REPO)
               for top in ("companion", "simbridge", "redline_mavlink", "tools")
               for p in (REPO / top).rglob("*") if p.is_file() and "__pycache__" not in p.parts}
    names = set()
    for folder in folders:
        top, *rest = folder.parts
        names.add(".".join([mapped.get(top, top), *rest]))
    assert names == set(config["packages"])


@pytest.mark.realtime  # starts the installed command as a process
def test_an_installed_command_runs() -> None:
    command = Path(sys.executable).with_name("redline-flight-metrics")
    assert command.exists(), REINSTALL
    run = subprocess.run([str(command), str(REPO / "tests" / "data" / "straight.mcap"), "--json"],
                         capture_output=True, text=True, timeout=60, check=False)
    assert run.returncode == 0, run.stderr
    assert json.loads(run.stdout)["success"] is True
