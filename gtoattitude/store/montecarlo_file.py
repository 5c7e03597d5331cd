"""The Monte Carlo result file (HDF5): layout, writing by sample ranges, reading.

Layout (one file per run)::

    /                       attrs: format, format_version, and the run header (scenario,
                            fingerprint, seed, n_samples, block_size, ... as given)
    /inputs/<name>          (N,) or (N, 2) float64   every input of every sample, SI
    /outputs/<name>         (N, ...)                 per-sample results (SI, rad)
    /run/blocks_done        (n_blocks,) bool         checkpoint: which blocks are written

Every dataset has a ``units`` attribute.  The inputs are stored as the Monte Carlo draws them:
under their SI names (``inputs/perigee_altitude`` in m, ``inputs/inclination`` in rad; the
TOML's ``[dispersions.perigee_altitude_km]`` in km is converted once, when the dispersions are
read, ``montecarlo/dispersions.py``), so are the ``dispersed_inputs`` and ``dispersions_json``
attributes.  What people read converts back at the edge: ``gtoattitude summary`` and the CSV
export (``store/result_csv.py``) show the TOML names and units (``scenarios.records.DISPERSED_INPUTS``).
Format version 2; version 1 held the inputs in the unit of their TOML names.

Every dataset is created at full size when the run starts and chunked by block, so writing
a block touches only its own rows; nothing in the file depends on the order in which blocks
were written, and an interrupted run that is resumed ends up with the same datasets, values
and attributes as one that was not.  h5py is imported here and nowhere else
(STYLE.md section 1).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path

import h5py
import numpy as np

from .paths import atomic_hdf5, check_output, edit_hdf5, reserve

__all__ = ["check_output", "create_run_file", "read_header", "RunFileWriter", "read_datasets",
           "read_attributes"]

FORMAT = "gtoattitude-montecarlo"
FORMAT_VERSION = 2
BLOCKS_DONE = "run/blocks_done"


def create_run_file(
    path,
    *,
    header: Mapping[str, object],
    columns: Mapping[str, tuple[tuple[int, ...], str]],
    n_samples: int,
    block_size: int,
    units: Mapping[str, str] | None = None,
) -> None:
    """Create an empty run file with every dataset at full size, atomically.

    The file is made in memory (no block is allocated yet: it holds the layout only) and
    written under a temporary name moved onto ``path`` when complete, so a failure (an
    attribute HDF5 cannot store, a full disk, Ctrl-C) leaves no file behind that would
    block the next run.

    Parameters
    ----------
    path : path-like
        File to create (replaced if it exists).
    header : mapping of str to str, int or float
        Run attributes stored on the root group.
    columns : mapping of str to (trailing shape, dtype)
        Dataset path (e.g. ``"outputs/z_final"``) to its per-sample shape and dtype.
    n_samples, block_size : int
    units : mapping of str to str, optional
        Dataset path to its ``units`` attribute.
    """
    n_blocks = -(-n_samples // block_size)
    with atomic_hdf5(path, overwrite=True, check=False, track_order=True) as f:
        f.attrs["format"] = FORMAT
        f.attrs["format_version"] = FORMAT_VERSION
        for key, value in header.items():
            f.attrs[key] = value
        for name, (trailing, dtype) in columns.items():
            shape = (n_samples, *trailing)
            ds = f.create_dataset(name, shape=shape, dtype=dtype, chunks=(min(block_size, n_samples), *trailing),
                                  fillvalue=0)
            if name in (units or {}):
                ds.attrs["units"] = units[name]
        f.create_dataset(BLOCKS_DONE, shape=(n_blocks,), dtype=bool, fillvalue=False).attrs["units"] = "bool"


def read_header(path) -> tuple[dict, np.ndarray]:
    """Root attributes and the ``blocks_done`` mask of a run file.

    Raises
    ------
    ValueError
        If the file is not a readable gtoattitude Monte Carlo file of this ``FORMAT_VERSION``.
    """
    try:
        with h5py.File(path, "r") as f:
            attrs = {key: _plain(value) for key, value in f.attrs.items()}
            if attrs.get("format") != FORMAT:
                raise ValueError(f"{path} is not a gtoattitude Monte Carlo file (format attribute {attrs.get('format')!r})")
            if attrs.get("format_version") != FORMAT_VERSION:
                raise ValueError(f"{path} is a Monte Carlo file of format_version {attrs.get('format_version')!r}, "
                                 f"this version reads {FORMAT_VERSION} (the inputs in SI); run it again")
            if BLOCKS_DONE not in f:
                raise ValueError(f"{path} is an incomplete Monte Carlo file (no {BLOCKS_DONE}, left by an older "
                                 "version that failed while creating it); start again with --overwrite")
            return attrs, f[BLOCKS_DONE][...]
    except OSError as exc:
        raise ValueError(f"{str(path)!r} cannot be read: it is damaged ({exc}); start again with --overwrite") from None


def _plain(value):
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.generic):
        return value.item()
    return value


class RunFileWriter:
    """Writes sample ranges into an existing run file and records finished blocks.

    Use as a context manager; ``flush`` after each chunk makes the checkpoint durable.  The
    disk space of each write is reserved first (`paths.reserve`), so a full disk stops the
    run with an ``OSError`` before HDF5 writes anything: the file stays as it was after the
    last ``flush``, and resumable.
    """

    def __init__(self, path):
        self.path = Path(path)
        self._file = h5py.File(path, "r+")
        self._reserved = self.path.stat().st_size

    def write(self, start: int, arrays: Mapping[str, np.ndarray]) -> None:
        """Write ``arrays`` (dataset path -> (n, ...) array) at rows ``start:start+n``."""
        need = 64 * 1024  # for the metadata the writes and the next flush add
        for name, values in arrays.items():
            ds = self._file[name]
            rows = ds.chunks[0]
            n_chunks = -(-(start + len(values)) // rows) - start // rows
            need += n_chunks * rows * ds.dtype.itemsize * int(np.prod(ds.shape[1:], dtype=np.int64))
        if reserve(self.path, self._reserved + need):
            self._reserved += need
        for name, values in arrays.items():
            self._file[name][start : start + len(values)] = values

    def mark_done(self, blocks: Iterable[int]) -> None:
        """Record ``blocks`` as written."""
        done = self._file[BLOCKS_DONE]
        for block in blocks:
            done[block] = True

    def flush(self) -> None:
        """Push everything written so far to disk."""
        self._file.flush()

    def close(self) -> None:
        """Close the file."""
        self._file.close()

    def __enter__(self) -> RunFileWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def read_datasets(path, names: Iterable[str] | None = None) -> dict[str, np.ndarray]:
    """Datasets of a run file as arrays (all ``inputs/`` and ``outputs/`` when ``names`` is None)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no Monte Carlo file at {path}")
    with h5py.File(path, "r") as f:
        if names is None:
            names = [f"{group}/{key}" for group in ("inputs", "outputs") if group in f for key in f[group]]
        missing = [name for name in names if name not in f]
        if missing:
            raise ValueError(f"{path} has no dataset(s) {', '.join(missing)}")
        return {name: f[name][...] for name in names}


def read_attributes(path) -> dict:
    """Root attributes of a run file."""
    return read_header(path)[0]


PLAN_GROUP = "plan"


def add_plan_group(path, *, attrs: Mapping[str, object], datasets: Mapping[str, tuple[np.ndarray, str]]) -> None:
    """Store a firing plan in the finished Monte Carlo file ``path`` as group ``/plan``, atomically.

    The file is edited in memory and its bytes replace ``path`` through a temporary file
    (`paths.edit_hdf5`); the root attribute ``kind`` becomes "plan".
    An interrupted call leaves the Monte Carlo file as it was.

    Parameters
    ----------
    path : path-like
    attrs : mapping of str to str, int or float
        Attributes of ``/plan``.
    datasets : mapping of str to (array, units)
        Datasets of ``/plan`` with their ``units`` attribute.
    """
    with edit_hdf5(path) as f:
        if PLAN_GROUP in f:
            del f[PLAN_GROUP]
        group = f.create_group(PLAN_GROUP)
        for key, value in attrs.items():
            group.attrs[key] = value
        for name, (data, units) in datasets.items():
            data = np.asarray(data)
            if data.dtype.kind == "U":
                ds = group.create_dataset(name, data=data.astype(object), dtype=h5py.string_dtype())
            else:
                ds = group.create_dataset(name, data=data)
            ds.attrs["units"] = units
        f.attrs["kind"] = PLAN_GROUP


def read_plan_group(path) -> tuple[dict, dict[str, np.ndarray]] | None:
    """Attributes and datasets of ``/plan`` (strings as ``str``), or None for a plain Monte Carlo file."""
    with h5py.File(path, "r") as f:
        if PLAN_GROUP not in f:
            return None
        group = f[PLAN_GROUP]
        data = {}
        for name, ds in group.items():
            value = ds[()]
            data[name] = ds.asstr()[()] if ds.dtype.kind in "OST" else value
        return {k: _plain(v) for k, v in group.attrs.items()}, data
