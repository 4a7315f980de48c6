"""Flying many missions: in this process (one worker) or in a local process pool whose workers
start once and fly mission after mission (docs/design.md, "Scoreboard").

Rows come back in the missions' order whatever order the workers finish in, so serial and
pooled runs give the same rows. A worker that dies breaks the pool: the missions it had not
flown yet are ``crashed`` rows, and the run still ends with every row and its table.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool

from simbridge.eval.missions import Mission, Row, crashed_row, fly_mission

log = logging.getLogger(__name__)

Progress = Callable[[Row], None]  # called once per finished mission, in finishing order


def default_workers() -> int:
    """The machine's cores (the cores this process may run on, where the OS says)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def fly_all(missions: Sequence[Mission], workers: int, progress: Progress | None = None
            ) -> list[Row]:
    """Every mission's row, in the missions' order."""
    if workers <= 1 or len(missions) <= 1:
        rows = []
        for m in missions:
            rows.append(fly_mission(m))
            if progress:
                progress(rows[-1])
        return rows
    return _pooled(missions, min(workers, len(missions)), progress)


def _pooled(missions: Sequence[Mission], workers: int, progress: Progress | None) -> list[Row]:
    # spawn: a fresh interpreter per worker (no inherited threads or locks), paid once each.
    context = multiprocessing.get_context("spawn")
    rows: dict[int, Row] = {}
    with ProcessPoolExecutor(workers, mp_context=context, initializer=_quiet) as pool:
        futures: dict[Future[Row], int] = {
            pool.submit(fly_mission, m): i for i, m in enumerate(missions)}
        try:
            for future in as_completed(futures):
                i = futures[future]
                try:
                    rows[i] = future.result()
                except BrokenProcessPool as exc:  # a worker died (killed, out of memory)
                    rows[i] = crashed_row(missions[i], f"BrokenProcessPool: {exc}")
                if progress:
                    progress(rows[i])
        except BaseException:  # Ctrl-C: drop the missions not started, end the ones flying
            pool.shutdown(cancel_futures=True)
            raise
    return [rows[i] for i in range(len(missions))]


def _quiet() -> None:
    """A worker logs warnings only: the parent's progress bar is the run's one display."""
    logging.basicConfig(level=logging.WARNING)
