"""Every mission's row written out: ``--json PATH`` (a list of objects, null for a number a
mission has not got) and ``--csv PATH`` (a header row, then one line per mission; empty cells
for the same)."""

from __future__ import annotations

import csv
import json
from collections.abc import Sequence
from pathlib import Path

from simbridge.eval.missions import ROW_FIELDS, Row


def write_json(rows: Sequence[Row], path: Path) -> None:
    """The rows as a JSON list, keys in :data:`ROW_FIELDS` order."""
    path.write_text(json.dumps([{k: r[k] for k in ROW_FIELDS} for r in rows], indent=1) + "\n",
                    encoding="utf-8")


def write_csv(rows: Sequence[Row], path: Path) -> None:
    """The rows as CSV with a header; None is an empty cell."""
    with path.open("w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=ROW_FIELDS, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r[k] is None else r[k]) for k in ROW_FIELDS})
