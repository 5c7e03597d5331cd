"""The ``gtoattitude`` command line.

Each sub-command lives in its own module of this package and exposes
``register(subparsers)``, which adds its parser and sets ``func`` (a callable taking the parsed
``argparse.Namespace`` and returning an exit code), and ``compiles=True`` if it runs numba
kernels (then ``cli/_progress.compile_notice`` tells the user while they compile).  Modules
are discovered automatically, so adding a command means adding a module.  Heavy imports belong inside ``func``, keeping
``gtoattitude --help`` fast.

Errors a user can fix (bad input, a missing file, an existing output, an unknown option, a full,
read-only or over-quota disk, a file-size limit) end the run with a one-line reason on stderr and
exit code 2 (naming the file, and ``--resume`` when a ``.partial`` holds the run so far); nothing
else is caught.  Output piped into a program that stops reading (``gtoattitude summary run.h5 |
head``) ends quietly.
"""

from __future__ import annotations

import argparse
import errno
import importlib
import os
import pkgutil
import sys

from .. import __version__

USER_ERRORS = (ValueError, FileNotFoundError, FileExistsError, PermissionError, IsADirectoryError, NotADirectoryError)
DISK_ERRORS = (errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EFBIG)
"""errno of a write the disk refused (full, over quota, read-only, over the file-size limit): one line."""


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line (the usage is in ``--help``)."""

    def error(self, message: str):
        """Print ``<prog>: error: <message>`` and exit with code 2."""
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every discovered sub-command registered."""
    parser = _Parser(
        prog="gtoattitude",
        description="Spin-axis drift of spinning satellites in GTO under free-molecular-flow torques.",
    )
    parser.add_argument("--version", action="version", version=f"gtoattitude {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{__name__}.{info.name}")
        module.register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``gtoattitude`` console command."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        if getattr(args, "compiles", False):  # commands that run numba kernels
            from ._progress import compile_notice

            with compile_notice(quiet=getattr(args, "quiet", False)):
                return int(args.func(args) or 0)
        return int(args.func(args) or 0)
    except USER_ERRORS as exc:
        print(f"gtoattitude {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:  # its text, if any, says how to continue
        print(f"gtoattitude {args.command}: interrupted" + (f"; {exc}" if str(exc) else ""), file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader went away: send what is still buffered nowhere (Python docs, "Note on SIGPIPE")
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except OSError as exc:
        if exc.errno not in DISK_ERRORS:
            raise
        name = str(exc.filename or "output")
        kept = name.endswith(".partial") and os.path.isfile(name)  # the checkpoints so far
        then = ("free some space and continue with --resume" if kept
                else "free some space or write elsewhere")
        print(f"gtoattitude {args.command}: error: {name}: {exc.strerror} ({then})", file=sys.stderr)
        return 2
