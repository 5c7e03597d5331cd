"""CSV tables of named columns (the figure scripts' data beside their PNGs); burn lists: ``store/csv_tables``."""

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

