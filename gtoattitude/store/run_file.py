"""HDF5 run files: write a propagation history atomically, read it back (layout: docs/hdf5-layout.md).

h5py is imported here and nowhere else.  A file is written to a temporary file in the
destination folder and moved into place with ``os.replace`` only once it is complete, so an
error or Ctrl-C mid-write never leaves a partial or corrupt file (the temporary is removed).

A long run checkpoints its finished member chunks into a *partial file* (``run.h5.partial``):
an append-only sequence of checksummed entries, a JSON header then one ``.npz`` image per
chunk (uncompressed) holding the arrays the run file will store.  An entry counts only once it is complete
and its SHA-256 matches, so a kill at any moment leaves the chunks of the previous entry or of
the new one; a torn last entry is ignored and cut off at the next append.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import hashlib
import io
import json
import os
import struct
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .. import __version__
from ..propagator.loop.revolutions import RECORD_FIELDS, History
from ..propagator.loop.state import STATUS, EnsembleState
from .paths import atomic_file, atomic_hdf5

FORMAT_NAME = "gtoattitude-run"
FORMAT_VERSION = 1
EPOCH_UNITS = "ns since 1970-01-01T00:00:00 UTC (int64)"
ELEMENT_COLUMNS = "a, e, i, raan, argp, mean_anomaly"
ELEMENT_UNITS = "m, -, rad, rad, rad, rad"
RUN_COMPRESSION = dict(compression="lzf", shuffle=True, fletcher32=True)
"""h5py's LZF filter behind the shuffle filter, with HDF5's Fletcher-32 checksum of every chunk
(LZF has none: without it a damaged chunk could read back as wrong numbers).  For 1e4 members x
20 passes of a run with density variability (scripts/bench_propagate.py --write-time) it writes
several times faster than gzip level 4 for a file ~15 % larger; h5py reads it everywhere, other
HDF5 tools need the LZF filter plugin."""
_CHUNK_PASSES = 256
_CHUNK_MEMBERS = 4096
PARTIAL_FORMAT = "gtoattitude-run-partial"
_ENTRY = struct.Struct("<4sQ32s")  # kind, payload length in bytes, SHA-256 of the payload
_HEADER, _CHUNK = b"HEAD", b"CHNK"


@dataclass(frozen=True, slots=True)
class RunFile:
    """Contents of a run file.

    Attributes
    ----------
    attrs : dict
        Root attributes (scenario TOML, package version, seed, sizes, ...).
    records : dict[str, ndarray]
        ``/perigee`` datasets, shape (n_passes, N, ...); ``epoch`` as datetime64[ns].
    initial, final : dict[str, ndarray]
        ``/initial`` and ``/final`` state datasets, shape (N, ...).
    units : dict[str, str]
        Unit attribute of every ``/perigee`` dataset.
    """

    attrs: dict
    records: dict
    initial: dict
    final: dict
    units: dict

    @property
    def n_passes(self) -> int:
        """Number of passes recorded."""
        return int(self.attrs["n_passes"])

    @property
    def n_members(self) -> int:
        """Number of ensemble members."""
        return int(self.attrs["n_members"])


def _chunks(shape: tuple[int, ...], per_pass: bool) -> tuple[int, ...]:
    """(passes, members, ...) chunked as (256, 4096, all); state arrays (members, ...) as (4096, all)."""
    if not per_pass:
        return (min(shape[0], _CHUNK_MEMBERS),) + tuple(shape[1:])
    second = (min(shape[1], _CHUNK_MEMBERS),) if len(shape) >= 2 else ()
    return (min(shape[0], _CHUNK_PASSES),) + second + tuple(shape[2:])


def _dataset(group, name: str, data: np.ndarray, compression=None, **attrs):
    if np.issubdtype(data.dtype, np.datetime64):
        data = data.astype("datetime64[ns]").astype(np.int64)
        attrs["units"] = EPOCH_UNITS
    if data.size == 0 or data.ndim == 0:  # HDF5 cannot chunk an empty dimension
        ds = group.create_dataset(name, data=data)
    else:
        ds = group.create_dataset(name, data=data, chunks=_chunks(data.shape, group.name == "/perigee"),
                                  **(RUN_COMPRESSION if compression is None else compression))
    for key, value in attrs.items():
        ds.attrs[key] = value
    return ds


def state_arrays(state: EnsembleState) -> dict[str, np.ndarray]:
    """The datasets of an ``/initial`` or ``/final`` group, from ``state``."""
    el = state.elements
    return {
        "epoch": np.asarray(el.epoch),
        "mean_elements": np.stack([el.a, el.e, el.i, el.raan, el.argp, el.mean_anomaly], axis=-1),
        "spin_axis": state.spin_axis, "angular_momentum": state.angular_momentum, "log_factor": state.log_factor,
        "passes": state.passes, "status": state.status,
    }


_STATE_ATTRS = {"mean_elements": dict(units=ELEMENT_UNITS, columns=ELEMENT_COLUMNS),
                "spin_axis": dict(units="-", frame="EME2000"), "angular_momentum": dict(units="N m s")}


def _write_state(group, arrays: dict[str, np.ndarray], compression=None) -> None:
    for name, data in arrays.items():
        _dataset(group, name, np.asarray(data), compression,
                 **_STATE_ATTRS.get(name, {} if name == "epoch" else {"units": "-"}))


@dataclass(frozen=True, slots=True)
class RunArrays:
    """What a run file stores, as arrays: ``/perigee``, ``/initial`` and ``/final`` datasets.

    Attributes
    ----------
    records : dict[str, ndarray]
        Fields of ``RECORD_FIELDS``, shape (n_passes, N, ...).
    initial, final : dict[str, ndarray]
        :func:`state_arrays` of the states, shape (N, ...).
    """

    records: dict
    initial: dict
    final: dict

    @classmethod
    def from_history(cls, history: History) -> RunArrays:
        """The arrays of ``history`` (no copy)."""
        return cls(dict(history.records), state_arrays(history.initial), state_arrays(history.final))

    @classmethod
    def concatenate(cls, parts: Sequence[RunArrays]) -> RunArrays:
        """The members of ``parts`` in order, values unchanged (records along axis 1, states along axis 0)."""
        def join(groups, axis):
            return {name: np.concatenate([g[name] for g in groups], axis=axis) for name in groups[0]}

        if len(parts) == 1:
            return parts[0]
        return cls(join([p.records for p in parts], 1), join([p.initial for p in parts], 0),
                   join([p.final for p in parts], 0))

    @property
    def n_members(self) -> int:
        """Number of members N."""
        return int(np.shape(self.initial["passes"])[0])

    @property
    def n_passes(self) -> int:
        """Number of recorded passes."""
        return int(np.shape(next(iter(self.records.values())))[0]) if self.records else 0


def write_run(path, history: History | RunArrays, *, scenario_text: str, scenario_name: str, scenario_source: str,
              seed: int | None, overwrite: bool = False, extra_attrs: dict | None = None,
              compression: dict | None = None) -> Path:
    """Write ``history`` to ``path`` atomically (temporary file + ``os.replace``).

    Parameters
    ----------
    path : path-like
        Destination ``.h5`` file.
    history : History or RunArrays
        From ``propagator.loop.revolutions.propagate_ensemble``, or the concatenated arrays of
        its chunks (:meth:`RunArrays.concatenate`; written as they are).
    scenario_text, scenario_name, scenario_source : str
        Stored as root attributes (the TOML text makes the file self-describing).
    seed : int or None
        Random seed of the run (stored as -1 when None).
    overwrite : bool
        Replace an existing file.
    extra_attrs : dict, optional
        More root attributes (str or numbers).
    compression : dict, optional
        ``h5py.Group.create_dataset`` filter keywords (default :data:`RUN_COMPRESSION`; ``{}``: none).

    Returns
    -------
    Path
        ``path``.
    """
    arrays = history if isinstance(history, RunArrays) else RunArrays.from_history(history)
    with atomic_hdf5(path, overwrite=overwrite) as f:
        root = {
            "format": FORMAT_NAME, "format_version": FORMAT_VERSION, "gtoattitude_version": __version__,
            "scenario_name": scenario_name, "scenario_source": scenario_source, "scenario_toml": scenario_text,
            "seed": -1 if seed is None else int(seed), "n_members": arrays.n_members,
            "n_passes": arrays.n_passes, "recorded_fields": ", ".join(arrays.records),
            "created_utc": _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat(),
        }
        root.update(extra_attrs or {})
        for key, value in root.items():
            f.attrs[key] = value
        codes = f.create_group("status_codes")
        for code, name in STATUS.items():
            codes.attrs[str(code)] = name
        perigee = f.create_group("perigee")
        for name, data in arrays.records.items():
            spec = RECORD_FIELDS[name]
            attrs = {"units": spec.unit, "description": spec.meaning}
            if name.endswith("elements"):
                attrs["columns"] = ELEMENT_COLUMNS
            _dataset(perigee, name, np.asarray(data), compression, **attrs)
        _write_state(f.create_group("initial"), arrays.initial, compression)
        _write_state(f.create_group("final"), arrays.final, compression)
    return path


# ------------------------------------------------------------------ partial file (checkpoints of a run)


@dataclass(frozen=True, slots=True)
class PartialRun:
    """The checkpoints of an unfinished run.

    Attributes
    ----------
    path : Path
        The partial file.
    header : dict
        What identifies the run (written first, compared on resume).
    chunks : tuple of RunArrays
        The finished member chunks, in order.
    end : int
        Byte offset after the last complete entry (where the next one goes).
    """

    path: Path
    header: dict
    chunks: tuple
    end: int


def _entry(kind: bytes, payload: bytes) -> bytes:
    return _ENTRY.pack(kind, len(payload), hashlib.sha256(payload).digest()) + payload


def create_partial(path, header: dict) -> PartialRun:
    """Start the partial file ``path`` with ``header`` (JSON-serialisable), replacing any old one atomically."""
    path = Path(path)
    data = _entry(_HEADER, json.dumps({"format": PARTIAL_FORMAT, **header}, sort_keys=True).encode())
    with atomic_file(path) as tmp_name, open(tmp_name, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    return PartialRun(path, json.loads(data[_ENTRY.size:]), (), len(data))


def _npz_bytes(chunk: RunArrays) -> bytes:
    buffer = io.BytesIO()
    groups = {"perigee": chunk.records, "initial": chunk.initial, "final": chunk.final}
    # uncompressed: zlib costs ~3 s per 2e5 member-passes of varied values, more than their physics
    np.savez(buffer, **{f"{g}/{name}": np.asarray(v) for g, arrays in groups.items() for name, v in arrays.items()})
    return buffer.getvalue()


def _chunk_from_npz(payload: bytes) -> RunArrays:
    groups = {"perigee": {}, "initial": {}, "final": {}}
    with np.load(io.BytesIO(payload), allow_pickle=False) as npz:
        for key in npz.files:
            group, name = key.split("/", 1)
            groups[group][name] = npz[key]
    return RunArrays(groups["perigee"], groups["initial"], groups["final"])


def append_chunk(partial: PartialRun, chunk: RunArrays) -> PartialRun:
    """Append one finished chunk to the partial file (after its last complete entry) and fsync it.

    A write the disk refuses (full, over quota, over a file-size limit) raises ``OSError``
    naming the partial file, which is cut back to its complete entries: still resumable.
    """
    data = _entry(_CHUNK, _npz_bytes(chunk))
    with open(partial.path, "r+b") as f:
        f.truncate(partial.end)  # drop a torn entry left by a kill
        f.seek(partial.end)
        try:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        except OSError as exc:
            with contextlib.suppress(OSError):
                f.truncate(partial.end)
            raise OSError(exc.errno, exc.strerror, str(partial.path)) from None
    return replace(partial, chunks=partial.chunks + (chunk,), end=partial.end + len(data))


def read_partial(path) -> PartialRun:
    """Read a partial file: its header and every complete chunk (a torn last entry is ignored).

    Raises
    ------
    FileNotFoundError
        No such file.
    ValueError
        The file does not start with a complete partial-file header.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"partial file {str(path)!r} does not exist")
    header, chunks, end = None, [], 0
    file_size = path.stat().st_size
    with open(path, "rb") as f:
        while True:
            head = f.read(_ENTRY.size)
            if len(head) < _ENTRY.size:
                break
            kind, size, digest = _ENTRY.unpack(head)
            if size > file_size - f.tell():  # a torn entry, or not a partial file: never read past the end
                break
            payload = f.read(size)
            if len(payload) < size or hashlib.sha256(payload).digest() != digest or kind != (
                    _HEADER if header is None else _CHUNK):
                break
            if header is None:
                header = json.loads(payload)
            else:
                chunks.append(_chunk_from_npz(payload))
            end += _ENTRY.size + size
    if header is None or header.get("format") != PARTIAL_FORMAT:
        raise ValueError(f"{str(path)!r} cannot be read: it is damaged or not a gtoattitude partial run file; "
                         "delete it or use --overwrite")
    return PartialRun(path, header, tuple(chunks), end)


def _read_group(group) -> tuple[dict, dict]:
    data, units = {}, {}
    for name, ds in group.items():
        if ds is None:  # a link whose object cannot be opened: a damaged file (store.kinds.reading says so)
            raise KeyError(f"{group.name}/{name}: the object cannot be opened")
        value = ds[()]
        if ds.attrs.get("units") == EPOCH_UNITS:
            value = np.asarray(value).astype("datetime64[ns]")
        data[name] = value
        units[name] = ds.attrs.get("units", "")
    return data, units


def read_run(path) -> RunFile:
    """Read a run file written by :func:`write_run`.

    Raises
    ------
    FileNotFoundError
        No such file.
    ValueError
        The file is not an HDF5 run file of this format.
    """
    import h5py

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"run file {str(path)!r} does not exist")
    try:
        f = h5py.File(path, "r")
    except OSError:
        raise ValueError(f"{str(path)!r} is not an HDF5 file") from None
    with f:
        if f.attrs.get("format") != FORMAT_NAME:
            raise ValueError(f"{str(path)!r} is not a gtoattitude run file (no format = {FORMAT_NAME!r} attribute)")
        attrs = {k: (v.item() if isinstance(v, np.generic) else v) for k, v in f.attrs.items()}
        records, units = _read_group(f["perigee"])
        initial, _ = _read_group(f["initial"])
        final, _ = _read_group(f["final"])
    return RunFile(attrs, records, initial, final, units)
