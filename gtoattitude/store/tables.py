"""CSV tables of named columns (the figure scripts' data beside their PNGs) and of rows (the burns of a campaign)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from .paths import atomic_file


def write_columns_csv(columns: dict[str, np.ndarray], path: Path, *, decimals: int = 12) -> None:
    """Write equal-length 1-D ``columns`` to CSV ``path``: a header of the keys, one row per index."""
    with atomic_file(path) as tmp, open(tmp, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(columns)
        writer.writerows(zip(*(np.round(np.asarray(v, dtype=float), decimals).tolist() for v in columns.values())))


def write_rows_csv(rows: list[dict], path: Path) -> None:
    """Write ``rows`` (dicts with the same keys: numbers or strings) to CSV ``path``: a header of the keys, one line each.

    Numbers are written by ``repr`` (every digit of a float64).
    """
    if not rows:
        raise ValueError("rows must hold at least one row (its keys make the header)")
    keys = list(rows[0])
    with atomic_file(path) as tmp, open(tmp, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(keys)
        writer.writerows([row[k] for k in keys] for row in rows)
