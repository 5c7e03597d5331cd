"""Checkpointing of a Monte Carlo run: where it writes, how it resumes, how it finishes.

A run writes into ``<output>.partial`` (same directory) and marks each block as done when
its chunk has been written and flushed.  When every block is done the partial file is moved
onto ``<output>`` with ``os.replace``, so the output appears atomically: it either does not
exist or is complete.  ``resume`` continues a partial file, but only one made by the same
run: same fingerprint (model, dispersions, sample count, block size) and same seed.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import montecarlo_file as montecarlo_hdf5
from .paths import check_output


def fingerprint(description: dict) -> str:
    """SHA-256 (hex) of a JSON-serialisable run description, keys sorted."""
    text = json.dumps(description, sort_keys=True, default=_json_default)
    return hashlib.sha256(text.encode()).hexdigest()


def _json_default(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return str(value)


def partial_path(output) -> Path:
    """The file a run writes into before it is complete."""
    output = Path(output)
    return output.with_name(output.name + ".partial")


@dataclass(frozen=True, slots=True)
class Checkpoint:
    """The file a run writes into and which of its blocks are already done.

    Parameters
    ----------
    path : Path
        The partial file.
    blocks_done : ndarray of bool, shape (n_blocks,)
    """

    path: Path
    blocks_done: np.ndarray

    @property
    def todo(self) -> list[int]:
        """Indices of the blocks still to compute, ascending."""
        return [int(b) for b in np.flatnonzero(~self.blocks_done)]


def check_start(output, *, resume: bool, overwrite: bool) -> None:
    """Refuse to start (or resume) a run into ``output`` before any work is done.

    Raises
    ------
    IsADirectoryError, FileNotFoundError, PermissionError
        ``output`` is a folder, its folder does not exist or is not writable; with
        ``resume``, there is no partial file to continue.
    FileExistsError
        ``output`` or its partial file exists and neither ``overwrite`` nor (for a partial
        file) ``resume`` was given.
    """
    output = Path(output)
    partial = partial_path(output)
    check_output(output, overwrite=True)
    if resume:
        if not partial.exists():
            where = f"{output} is already complete" if output.exists() else f"there is no {partial}"
            raise FileNotFoundError(f"nothing to resume: {where}")
        return
    if output.exists() and not overwrite:
        raise FileExistsError(f"{output} exists; pass --overwrite to replace it")
    if partial.exists() and not overwrite:
        raise FileExistsError(
            f"an interrupted run left {partial}; pass --resume to continue it or --overwrite to start again"
        )


def open_checkpoint(output, *, header: dict, columns: dict, n_samples: int, block_size: int,
                    resume: bool, overwrite: bool, units: dict | None = None) -> Checkpoint:
    """Create (or, with ``resume``, reopen) the partial file of a run.

    Parameters
    ----------
    output : path-like
        The final output file.
    header : dict
        Run attributes; its ``fingerprint``, ``seed``, ``scenario`` must match on resume.
    columns : dict
        Dataset path -> (trailing shape, dtype), see ``montecarlo_hdf5.create_run_file``.
    n_samples, block_size : int
    units : dict, optional
        Dataset path -> ``units`` attribute.
    resume : bool
        Continue an interrupted run instead of starting a new one.
    overwrite : bool
        Replace an existing output or partial file.

    Raises
    ------
    FileExistsError
        If the output (or a partial file) exists and neither ``overwrite`` nor (for a
        partial file) ``resume`` was given.
    FileNotFoundError
        If ``resume`` was given but there is no partial file.
    ValueError
        If the partial file belongs to another run (scenario, seed or settings differ).
    """
    output = Path(output)
    partial = partial_path(output)
    check_start(output, resume=resume, overwrite=overwrite)
    if resume:
        attrs, done = montecarlo_hdf5.read_header(partial)
        _check_same_run(partial, attrs, header)
        return Checkpoint(partial, done)
    montecarlo_hdf5.create_run_file(partial, header=header, columns=columns, n_samples=n_samples, block_size=block_size,
                                    units=units)
    n_blocks = -(-n_samples // block_size)
    return Checkpoint(partial, np.zeros(n_blocks, dtype=bool))


def _check_same_run(partial: Path, attrs: dict, header: dict) -> None:
    for key in ("scenario", "seed", "n_samples", "block_size", "fingerprint"):
        if attrs.get(key) != header[key]:
            what = {"fingerprint": "the scenario, its dispersions or the run settings differ"}.get(
                key, f"{key} is {attrs.get(key)!r} there, {header[key]!r} now"
            )
            raise ValueError(f"cannot resume {partial}: it belongs to another run ({what}); "
                             "use the original settings, or --overwrite to start again")


def finish(checkpoint: Checkpoint, output) -> Path:
    """Move the complete partial file onto ``output`` atomically (``os.replace``)."""
    _, done = montecarlo_hdf5.read_header(checkpoint.path)
    if not done.all():
        raise ValueError(f"{checkpoint.path} is incomplete: {int((~done).sum())} of {done.size} blocks are missing")
    os.replace(checkpoint.path, output)
    return Path(output)
