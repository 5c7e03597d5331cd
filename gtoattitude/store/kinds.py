"""Which command wrote a result file: the one place that tells run, filter, batch, Monte Carlo, plan and campaign-plan files apart.

``gtoattitude summary`` and ``gtoattitude plot`` dispatch on :func:`result_kind`.  A file
that is not HDF5, is truncated or damaged, or is HDF5 from another program gets a one-line
``ValueError`` that says so, before anything is read or drawn.
"""

from __future__ import annotations

import errno
from contextlib import contextmanager
from pathlib import Path

import h5py

from .batch_file import FORMAT_NAME as BATCH_FORMAT
from .campaign_file import FORMAT as CAMPAIGN_FORMAT
from .filter_file import FORMAT_NAME as FILTER_FORMAT
from .run_file import FORMAT_NAME as RUN_FORMAT
from .montecarlo_file import BLOCKS_DONE, PLAN_GROUP
from .montecarlo_file import FORMAT as MONTECARLO_FORMAT

KINDS = {RUN_FORMAT: "run", FILTER_FORMAT: "filter", BATCH_FORMAT: "batch", MONTECARLO_FORMAT: "montecarlo",
         CAMPAIGN_FORMAT: "campaign"}
"""Root ``format`` attribute -> kind; a Monte Carlo file with a ``/plan`` group is a "plan"."""

WRITERS = {"run": "gtoattitude propagate", "filter": "gtoattitude filter", "batch": "gtoattitude batch",
           "montecarlo": "gtoattitude montecarlo", "plan": "gtoattitude plan",
           "campaign": "gtoattitude plan (campaign)"}


def result_kind(path) -> str:
    """"run", "filter", "batch", "montecarlo", "plan" or "campaign": the kind of result file ``path``.

    Raises
    ------
    FileNotFoundError
        No such file.
    ValueError
        Not an HDF5 file, a damaged or truncated one, not written by gtoattitude, or the
        ``.partial`` file of an unfinished Monte Carlo run.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"result file {str(path)!r} does not exist")
    if not h5py.is_hdf5(path):
        raise ValueError(f"{str(path)!r} is not an HDF5 file")
    try:
        with h5py.File(path, "r") as f:
            fmt = f.attrs.get("format")
            fmt = fmt.decode() if isinstance(fmt, bytes) else fmt
            has_plan = PLAN_GROUP in f
            done = f[BLOCKS_DONE][()] if fmt == MONTECARLO_FORMAT and BLOCKS_DONE in f else None
    except OSError as exc:
        raise ValueError(f"{str(path)!r} cannot be read: it is damaged or truncated ({_first_line(exc)})") from None
    if fmt not in KINDS:
        raise ValueError(f"{str(path)!r} is not a gtoattitude result file (format attribute {fmt!r}; "
                         f"files of {', '.join(WRITERS.values())} are accepted)")
    kind = KINDS[fmt]
    if kind == "montecarlo" and (done is None or not done.all()):
        finished = "no" if done is None else f"{int(done.sum())} of {done.size}"
        raise ValueError(f"{str(path)!r} is an unfinished Monte Carlo run ({finished} blocks done); run the same "
                         "command with --resume to finish it")
    return "plan" if kind == "montecarlo" and has_plan else kind


_DISK_ERRNOS = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EROFS)
"""A write the disk refused: not a damaged input (``cli.main`` prints it as a disk error)."""


def _first_line(exc: Exception) -> str:
    return str(exc).splitlines()[0] if str(exc) else type(exc).__name__


@contextmanager
def reading(path):
    """Turn h5py's errors on a damaged result file (a dataset that cannot be read, a missing one) into a
    one-line ``ValueError``; the errors a user fixes otherwise (an existing PNG, a missing folder, a
    full disk while writing a plot: an error naming another file, or a disk errno) pass."""
    try:
        yield
    except (FileNotFoundError, FileExistsError, PermissionError, IsADirectoryError):
        raise
    except OSError as exc:
        if exc.errno in _DISK_ERRNOS or (exc.filename is not None and Path(exc.filename) != Path(path)):
            raise
        raise ValueError(f"{str(path)!r} cannot be read: it is damaged or incomplete ({_first_line(exc)})") from None
    except KeyError as exc:
        raise ValueError(f"{str(path)!r} cannot be read: it is damaged or incomplete ({_first_line(exc)})") from None
