"""redline-bench-eval: the scoreboard's missions per second, serial against a pool."""

from __future__ import annotations

import json

import pytest

from redline_tools.bench.eval import main


@pytest.mark.realtime  # starts the pool's worker processes
def test_prints_missions_per_second_and_that_both_gave_the_same_rows(
        capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--corpus", "default", "--presets", "paper,authors", "--workers", "2",
                 "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert (r["missions"], r["workers"], r["identical_rows"]) == (2, 2, True)
    assert r["serial_missions_per_s"] > 0 and r["pool_missions_per_s"] > 0
    assert r["speed_up"] == pytest.approx(r["pool_missions_per_s"] / r["serial_missions_per_s"])


def test_a_pool_of_no_workers_is_a_usage_error() -> None:
    with pytest.raises(SystemExit) as stopped:
        main(["--workers", "0"])
    assert stopped.value.code == 2
