"""``gtoattitude summary FILE.h5``: a text summary of any result file (propagate, filter, batch, montecarlo, plan)."""

from __future__ import annotations

import argparse


def register(subparsers) -> None:
    """Add the ``summary`` command."""
    p = subparsers.add_parser("summary", help="print a summary of a result file",
                              description="Print a summary of a result file. A run file (propagate): the header, a "
                                          "per-pass table (one satellite) or per-pass percentiles (ensemble), and "
                                          "final statistics; a filter file: the final estimate of each filter; a "
                                          "batch file: the solution and its residuals; a Monte Carlo file: the "
                                          "dispersion at the end; a plan file: the firing plan (or the campaign plan, burn by burn).")
    p.add_argument("run_file", help="HDF5 file written by `gtoattitude propagate`, `filter`, `batch`, `montecarlo` "
                                    "or `plan`")
    group = p.add_mutually_exclusive_group()
    group.add_argument("--per-pass", dest="per_pass", action="store_true", default=None,
                       help="run files: per-pass table of member 0 even for an ensemble")
    group.add_argument("--statistics", dest="per_pass", action="store_false",
                       help="run files: per-pass percentiles even for one satellite")
    p.add_argument("--csv", metavar="FILE", help="also write the file's table as CSV (units in the header; one row "
                   "per pass and member, filter node, batch pass, Monte Carlo sample or budget term)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing --csv file")
    p.set_defaults(func=run)


def summary_of(path, *, per_pass: bool | None = None) -> str:
    """The summary text of result file ``path``, whichever command wrote it.

    Raises
    ------
    FileNotFoundError, ValueError
        No such file; not a readable gtoattitude result file (one line, before any output).
    """
    from ..store.kinds import reading, result_kind

    kind = result_kind(path)
    with reading(path):
        if kind == "run":
            from ..store.run_file import read_run
            from ..outputs.run_report import summary_text

            return summary_text(read_run(path), per_pass=per_pass)
        if kind == "filter":
            from ..store.filter_file import read_filter_file
            from ..outputs.filter_report import filter_summary_text

            return filter_summary_text(read_filter_file(path))
        if kind == "batch":
            from ..store.batch_file import batch_summary_text, read_batch_file

            return batch_summary_text(read_batch_file(path))
        if kind == "campaign":
            from ..store.campaign_file import read_campaign_plan
            from ..outputs.campaign_report import campaign_plan_text

            return campaign_plan_text(read_campaign_plan(path))
        from ..firing.plan_file import load_plan
        from ..outputs.plan_report import format_plan, format_run_summary

        if kind == "plan":
            return format_plan(load_plan(path), engine=None).rstrip("\n")
        return format_run_summary(path, engine=None).rstrip("\n")


def run(args: argparse.Namespace) -> int:
    """Read the result file and print its summary (and write its CSV table with ``--csv``)."""
    from ..store.paths import check_output

    csv_path = check_output(args.csv, overwrite=args.overwrite, option="--csv", suffixes=(".csv",)) if args.csv else None
    print(summary_of(args.run_file, per_pass=args.per_pass))
    if csv_path:
        from ..store.result_csv import write_result_csv

        write_result_csv(csv_path, args.run_file)
        print(f"wrote {csv_path}")
    return 0
