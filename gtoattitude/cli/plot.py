"""``gtoattitude plot FILE.h5``: PNG figures of any result file (propagate, filter, montecarlo, plan)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def register(subparsers) -> None:
    """Add the ``plot`` command."""
    p = subparsers.add_parser(
        "plot", help="write PNG plots of a result file",
        description="Write PNG plots of a result file into a folder (default <file stem>-plots). Run file "
                    "(propagate): spin-axis RA/Dec track, |dz| per pass, drift from the initial axis, perigee "
                    "altitude, Sun aspect angle, density. Filter file: axis error with 3-sigma bounds, innovations, "
                    "NEES, FMF scale factor k, per filter. Monte Carlo file: the axes at the end with 1/2/3-sigma "
                    "ellipses and the |dz| histogram; plan file: the same at the firing apogee, with the target, "
                    "and the sensitivity bars.")
    p.add_argument("run_file", help="HDF5 file written by `gtoattitude propagate`, `filter`, `montecarlo` or `plan`")
    p.add_argument("-o", "--output", help="folder for the PNG files (default: <file stem>-plots)")
    p.add_argument("--overwrite", action="store_true", help="replace existing PNG files")
    p.add_argument("--quiet", action="store_true", help="no progress line, do not list the files written")
    p.set_defaults(func=run)


def prepare_plots(source: Path, folder: Path, *, overwrite: bool):
    """Read and check result file ``source``; return the function that writes its figures into ``folder``.

    Everything that can refuse the file (not a result file, damaged, nothing to draw) happens
    here, before any figure; the returned function returns the paths of the PNGs it wrote.

    Raises
    ------
    FileNotFoundError, FileExistsError, ValueError
        No such file, ``folder`` is a file, or nothing can be drawn.
    """
    from ..store.kinds import reading, result_kind
    from ..store.paths import check_output_folder

    kind = result_kind(source)
    if kind == "batch":
        raise ValueError(f"{str(source)!r} is a batch file: it holds one solution, nothing to plot here; "
                         "`gtoattitude summary` prints it and `gtoattitude batch --plot PNG` draws the observability "
                         "figure")
    if folder.exists() and not folder.is_dir():
        raise NotADirectoryError(f"-o {str(folder)!r} is a file, not a folder")
    check_output_folder(folder if folder.is_dir() else folder.parent, option="-o", path=folder)  # made if missing
    with reading(source):
        if kind == "run":
            from ..store.run_file import read_run
            from ..outputs.run_plots import check_plottable, plot_run

            from ..outputs.run_plots import missing_plots

            run = read_run(source)
            check_plottable(run)
            for name, field in missing_plots(run).items():
                print(f"gtoattitude plot: {name}.png not drawn: the run file has no {field!r} field "
                      f"(propagate --record {field})", file=sys.stderr)
            return lambda: plot_run(run, folder, overwrite=overwrite)
        if kind == "filter":
            from ..outputs.filter_plots import plot_filter_file

            return lambda: plot_filter_file(source, folder, overwrite=overwrite)
        stem = folder / source.stem
        if kind == "campaign":
            from ..store.campaign_file import read_campaign_plan
            from ..outputs.campaign_report import write_campaign_plots

            tables = read_campaign_plan(source)
            return lambda: list(write_campaign_plots(tables, stem, overwrite=overwrite).values())
        from ..firing.plan_file import load_plan
        from ..outputs.plan_report import write_plan_plots, write_run_plots

        if kind == "plan":
            plan = load_plan(source)
            return lambda: list(write_plan_plots(plan, stem, overwrite=overwrite).values())
        return lambda: list(write_run_plots(source, stem, overwrite=overwrite).values())


def run(args: argparse.Namespace) -> int:
    """Read the result file and write its figures."""
    from ..store.kinds import reading
    from ._progress import elapsed

    source = Path(args.run_file)
    folder = Path(args.output) if args.output else source.with_name(f"{source.stem}-plots")
    draw = prepare_plots(source, folder, overwrite=args.overwrite)
    with elapsed(f"plot: drawing the figures of {source} into {folder}", quiet=args.quiet), reading(source):
        written = draw()
    for path in written:
        if not args.quiet:
            print(path)
    return 0
