"""Output paths: every file a command will write checked before the work, and written atomically.

`check_output` is the one check of an output path (primary ``-o`` or secondary ``--report``,
``--ccsds``, ``--plot`` ...): the extension matches the format, nothing is in the way (a folder,
an existing file without ``--overwrite``), and the folder exists and is writable.  Its errors
are one line naming the option and the path (``cli.main`` prints them and exits with code 2).

`write_text_atomic` and `atomic_hdf5` write through a temporary file in the destination folder
and ``os.replace`` it into place only once complete, so an error, a full disk or Ctrl-C never
leaves a half-written file (the temporary is removed).

HDF5 never writes to the disk itself here: `atomic_hdf5` and `edit_hdf5` build the file in
memory and write its bytes with Python, and `reserve` claims the space of a block before
HDF5 writes it into a partial file.  A write HDF5 cannot complete leaves its library in a
state that crashes the process at exit (a segmentation fault), and the file unreadable; a
write Python cannot complete is an ``OSError`` (full disk: ``ENOSPC``, over quota,
``EFBIG`` over a file-size limit) that ``cli.main`` prints as one line.
"""

from __future__ import annotations

import contextlib
import errno
import io
import os
import tempfile
from collections.abc import Sequence
from pathlib import Path


def _folder(path: Path) -> Path:
    return path.parent if str(path.parent) else Path(".")


def check_output(path, *, overwrite: bool, option: str = "output", suffixes: Sequence[str] = ()) -> Path:
    """Refuse an output path before any work is done; return it as a ``Path``.

    Parameters
    ----------
    path : str or Path
        The file the command will write.
    overwrite : bool
        Whether an existing file may be replaced.
    option : str
        The option that named it (``"-o"``, ``"--report"``), for the message.
    suffixes : sequence of str
        Allowed extensions (lower case, with the dot); empty: any.

    Raises
    ------
    ValueError
        The extension is not one of ``suffixes``.
    IsADirectoryError, FileExistsError, FileNotFoundError, PermissionError
        ``path`` is a folder; it exists and ``overwrite`` is False; its folder does not exist
        (or is a file); its folder is not writable.
    """
    path = Path(path)
    name = f"{option} {str(path)!r}"
    if path.is_dir():
        raise IsADirectoryError(f"{name} is a folder; give a file name")
    if suffixes and path.suffix.lower() not in suffixes:
        raise ValueError(f"{name}: must end in {' or '.join(suffixes)}")
    if path.exists() and not overwrite:
        raise FileExistsError(f"{name} exists; use --overwrite to replace it")
    check_output_folder(_folder(path), option=option, path=path)
    return path


def check_output_folder(folder, *, option: str = "output", path=None) -> Path:
    """Refuse a folder that files will be written into (it must exist, be a folder and be writable).

    ``path``: the output path the folder belongs to, named in the message (default: the folder).
    """
    folder = Path(folder)
    name = f"{option} {str(path if path is not None else folder)!r}"
    for parent in (folder, *folder.parents):
        if parent.exists() and not parent.is_dir():
            raise NotADirectoryError(f"{name}: {str(parent)!r} is a file, not a folder")
    if not folder.is_dir():
        raise FileNotFoundError(f"{name}: folder {str(folder)!r} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise PermissionError(f"{name}: folder {str(folder)!r} is not writable")
    return folder


def check_plot_stem(stem, *, option: str = "--plots") -> Path:
    """Refuse a plot stem (files ``STEM_*.png``) whose folder cannot take them, before the work."""
    stem = Path(stem)
    check_output_folder(_folder(stem), option=option, path=stem)
    return stem


def default_file_mode() -> int:
    """0o666 minus the process umask: the mode ``open()`` would give a new file (mkstemp gives 0o600)."""
    umask = os.umask(0o022)
    os.umask(umask)
    return 0o666 & ~umask


@contextlib.contextmanager
def atomic_file(path):
    """The name of a temporary file beside ``path``, moved to ``path`` when the block succeeds, else removed."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=_folder(path), prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        yield tmp
        os.chmod(tmp, default_file_mode())
        os.replace(tmp, path)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        if exc.errno is None or exc.filename is not None:
            raise
        raise OSError(exc.errno, exc.strerror, str(path)) from None  # a write names no file: name the output
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_text_atomic(path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` through a temporary file and a rename: never half-written."""
    with atomic_file(path) as tmp:
        Path(tmp).write_text(text, encoding="utf-8")
    return Path(path)


@contextlib.contextmanager
def atomic_hdf5(path, *, overwrite: bool, check: bool = True, **file_options):
    """An h5py file open for writing, in memory, whose bytes go to ``path`` atomically on success.

    The path is checked first (`check_output`; ``check=False``: the caller did).  The file is
    built in memory (a ``BytesIO``: HDF5 never writes to the disk) and written with
    `atomic_file`, so a full disk is a plain ``OSError`` and ``path`` is never half-written.
    ``file_options``: more ``h5py.File`` arguments (``track_order=True``).
    """
    import h5py

    path = check_output(path, overwrite=overwrite) if check else Path(path)
    image = io.BytesIO()
    with h5py.File(image, "w", **file_options) as f:
        yield f
    with atomic_file(path) as tmp:
        Path(tmp).write_bytes(image.getbuffer())


@contextlib.contextmanager
def edit_hdf5(path):
    """An existing HDF5 file open for editing in memory; the edited bytes replace ``path`` atomically.

    An error (or Ctrl-C) inside the block leaves ``path`` as it was.
    """
    import h5py

    path = Path(path)
    image = io.BytesIO(path.read_bytes())
    with h5py.File(image, "r+") as f:
        yield f
    with atomic_file(path) as tmp:
        Path(tmp).write_bytes(image.getbuffer())


#: errno of a file system that cannot reserve space (the write then goes ahead unreserved)
_NO_RESERVE = (errno.EINVAL, errno.EOPNOTSUPP, errno.ENOSYS, errno.ENODEV)


def reserve(path, size: int) -> bool:
    """Claim disk space so that ``path`` can grow to ``size`` bytes without a write failing.

    ``os.posix_fallocate``: blocks are allocated (the file may grow to ``size``; HDF5 truncates
    it to what it uses when it closes the file).  Returns False where the system or file
    system cannot reserve space.

    Raises
    ------
    OSError
        The disk is full (``ENOSPC``), over quota (``EDQUOT``) or ``size`` is over the
        process's file-size limit (``EFBIG``); ``filename`` is ``path``.
    """
    fallocate = getattr(os, "posix_fallocate", None)
    if fallocate is None:
        return False
    with open(path, "r+b") as fh:
        try:
            fallocate(fh.fileno(), 0, int(size))
        except OSError as exc:
            if exc.errno in _NO_RESERVE:
                return False
            raise OSError(exc.errno, exc.strerror, str(path)) from None
    return True


def file_stem(name: str) -> str:
    """``name`` (a scenario's) as a file stem: letters, digits, '.', '_' and '-' kept, '_' for the rest.

    A name is never a path: separators and '..' become '_', a leading dot is dropped (no hidden
    files), and an empty result is "scenario".
    """
    stem = "".join(c if c.isascii() and (c.isalnum() or c in "._-") else "_" for c in str(name))
    stem = stem.replace("..", "_").lstrip(".")
    return stem or "scenario"
