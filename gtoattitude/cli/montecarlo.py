"""``gtoattitude montecarlo``: a dispersed ensemble of a scenario into one HDF5 file.

A scenario with ``[[apogee_burn]]`` tables: the members flown through the burns (``firing/campaign_plan.py``)
and on to the scenario's revolutions (``firing/campaign_coast.py``), into the campaign plan file
(``store/campaign_file.py``).
"""

from __future__ import annotations

import argparse
import contextlib


def add_run_options(parser: argparse.ArgumentParser, *, command: str, default_samples: int | None) -> None:
    """Options shared by ``montecarlo`` and ``plan``: sampling, engine, checkpointing."""
    from ._options import SEED_HELP

    parser.add_argument("scenario", help="built-in scenario name or path to a scenario .toml")
    parser.add_argument("--samples", type=int, required=default_samples is None, default=default_samples,
                        help="number of Monte Carlo samples (>= 1)" + (f"; default {default_samples}" if default_samples else ""))
    parser.add_argument("-o", "--output", help=f"HDF5 file to write (default <scenario name>-{command}.h5)")
    parser.add_argument("--seed", type=int, help=SEED_HELP)
    parser.add_argument("--dispersions", metavar="TOML", help="take the [dispersions] table from this file")
    parser.add_argument("--chunk-size", type=int, default=65536,
                        help="samples per chunk sent to a worker, rounded up to whole blocks (default 65536)")
    parser.add_argument("--block-size", type=int, default=4096,
                        help="samples per random-number block; part of the run's identity (default 4096)")
    engine = parser.add_mutually_exclusive_group()
    engine.add_argument("--workers", type=int, help="run chunks in N local processes")
    engine.add_argument("--dask-local", type=int, metavar="N", help="start a local Dask cluster of N workers")
    engine.add_argument("--scheduler", metavar="ADDR", help="Dask scheduler address, e.g. tcp://host:8786")
    parser.add_argument("--scheduler-timeout", type=float, default=10.0, metavar="S",
                        help="seconds to wait for the Dask scheduler (default 10)")
    parser.add_argument("--resume", action="store_true", help="continue the interrupted run left in OUTPUT.partial")
    parser.add_argument("--overwrite", action="store_true", help="replace an existing output")
    parser.add_argument("--plots", metavar="STEM", help="write PNG plots as STEM_*.png")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def check_run_outputs(args, outputs=()) -> None:
    """What can be refused before the work: seed, sizes, the output, the plots and ``outputs``.

    Fills in the defaults (`_options`): ``args.output`` (``<scenario>-<command>.h5``) and
    ``args.seed`` (``--seed``, else the interrupted run's on ``--resume``, else 0).

    ``outputs``: more ``(option, path, suffixes)`` the command writes (``path`` None: not asked for).

    Raises
    ------
    ValueError, FileExistsError, FileNotFoundError, IsADirectoryError, NotADirectoryError, PermissionError
        With a one-line message naming the option.
    """
    from ..scenarios.loader import load_scenario
    from ..store.checkpoint import check_start, partial_path
    from ..store.montecarlo_file import read_header
    from ..store.paths import check_output, check_plot_stem
    from ._options import check_seed, default_output, run_seed

    check_seed(args.seed)
    if args.output is None:
        args.output = default_output(load_scenario(args.scenario).name, args.command)
    for option, value in (("--samples", args.samples), ("--chunk-size", args.chunk_size),
                          ("--block-size", args.block_size)):
        if value < 1:
            raise ValueError(f"{option} must be an integer >= 1, got {value}")
    check_output(args.output, overwrite=True, option="-o", suffixes=(".h5",))  # an existing one: check_start
    check_start(args.output, resume=args.resume, overwrite=args.overwrite)
    resumed = read_header(partial_path(args.output))[0].get("seed") if args.resume else None
    args.seed = run_seed(args.seed, resumed)  # the interrupted run's, unless --seed says otherwise
    if args.plots:
        check_plot_stem(args.plots)
    for option, path, suffixes in outputs:
        if path:
            check_output(path, overwrite=args.overwrite, option=option, suffixes=suffixes)


def check_run_memory(args, n_revolutions: int) -> None:
    """Refuse a run whose output would not fit on the disk, or its chunks' records in memory (``_options``)."""
    from ._options import MONTECARLO_MEMBER_PASS_BYTES, check_disk, check_memory

    check_disk(args.output, args.samples)
    workers = args.workers or args.dask_local or 1
    check_memory(n_revolutions, min(args.chunk_size, args.samples) * workers,
                 member_pass_bytes=MONTECARLO_MEMBER_PASS_BYTES)


@contextlib.contextmanager
def resume_hint(output):
    """On Ctrl-C, say what the partial file holds and how to continue (``cli.main`` prints it, exit code 130)."""
    try:
        yield
    except KeyboardInterrupt:
        from ..store.checkpoint import partial_path
        from ..store.montecarlo_file import read_header

        partial = partial_path(output)
        if not partial.exists():
            raise
        _, done = read_header(partial)
        raise KeyboardInterrupt(f"{int(done.sum())} of {done.size} blocks are saved in {partial}; run the same "
                                "command with --resume to continue") from None


def open_engine(args):
    """The engine the options ask for; a scheduler that does not answer, or no Dask, becomes a ValueError."""
    from ..montecarlo.engines import EngineUnavailableError, make_engine

    try:
        return make_engine(workers=args.workers, dask_local=args.dask_local, scheduler=args.scheduler,
                           timeout_s=args.scheduler_timeout)
    except (EngineUnavailableError, ImportError) as exc:
        raise ValueError(str(exc)) from None


def progress_bar(total: int, quiet: bool, desc: str):
    """A tqdm bar of samples on stderr (``cli/_progress.bar``), off with ``quiet``."""
    from ._progress import bar

    return bar(total, desc, unit="sample", quiet=quiet, unit_scale=True)


def register(subparsers) -> None:
    """Add the ``montecarlo`` sub-command."""
    parser = subparsers.add_parser(
        "montecarlo", help="Monte Carlo dispersion of a scenario (HDF5 output)",
        description="Propagate a dispersed ensemble of a scenario (its [dispersions] table, or --dispersions) "
                    "and write every sample into one HDF5 file; results do not depend on --chunk-size or the engine. "
                    "A scenario with [[apogee_burn]] tables: every member flies the commanded burns with its "
                    "execution errors ([engine] thrust/Isp/pointing sigmas), then on to [propagation] revolutions, "
                    "into the campaign plan file of `plan` (no constraints; --revolutions, --initial-from and the "
                    "engines do not apply); with [[manoeuvre]] tables the members first fly the chain to the first "
                    "burn as `plan` flies it (closed loop through its [[determination]] tables).",
    )
    add_run_options(parser, command="montecarlo", default_samples=None)
    parser.add_argument("--revolutions", type=int, help="perigee passes (default: propagation.revolutions)")
    parser.add_argument("--initial-from", metavar="RESULT_H5", help="start from a filter or batch file's last estimate (axis, "
                        "2x2 covariance, FMF scale factor), after the perigee passes made before it")
    parser.add_argument("--filter-method", choices=("ekf", "ukf"), help="which estimate of a filter file's --initial-from")
    parser.set_defaults(func=run, compiles=True)


def run(args) -> int:
    """Run the Monte Carlo and print its summary."""
    from ..firing.operations import with_scenario_manoeuvre
    from ..montecarlo.propagation import problem_from_scenario
    from ..outputs.plan_report import format_run_summary, write_run_plots
    from ..montecarlo.runner import run_montecarlo
    from ..scenarios.loader import load_scenario

    check_run_outputs(args)
    scenario = load_scenario(args.scenario)
    if scenario.apogee_burns:
        return _run_campaign(args, scenario)
    problem, firing = problem_from_scenario(args.scenario, n_samples=args.samples, seed=args.seed,
                                            chunk_size=args.chunk_size, block_size=args.block_size,
                                            dispersions_file=args.dispersions, n_revolutions=args.revolutions)
    if args.initial_from:
        from ..firing.handoff import estimate_from_filter_file, problem_from_estimate

        estimate = estimate_from_filter_file(args.initial_from, args.filter_method,
                                             scenario_epoch=problem.model.setup.elements.epoch)
        problem, _ = problem_from_estimate(problem, estimate)
    else:
        problem = with_scenario_manoeuvre(problem, firing)  # a [[manoeuvre]] event, if the scenario has one
    check_run_memory(args, problem.model.n_revolutions)
    with open_engine(args) as engine, progress_bar(args.samples, args.quiet, "montecarlo") as bar, \
            resume_hint(args.output):
        path = run_montecarlo(problem, args.output, engine=engine, resume=args.resume, overwrite=args.overwrite,
                              progress=bar.update)
        description = engine.description
    print_with_plots(lambda plots: format_run_summary(path, engine=description, plots=plots),
                     lambda: write_run_plots(path, args.plots) if args.plots else None)
    return 0


_NOT_FOR_CAMPAIGNS = ("revolutions", "initial_from", "filter_method", "workers", "dask_local", "scheduler", "resume")
"""Options of ``montecarlo`` a campaign scenario refuses (its members fly the scenario's revolutions, in one process)."""


def _run_campaign(args, scenario) -> int:
    """Fly the members through the scenario's burns (``firing.campaign_run.run_campaign``: through its
    ``[[manoeuvre]]`` chain first, as ``plan`` flies it), store them.

    The file is the campaign plan file (``store/campaign_file.py``, header ``command`` =
    "montecarlo"): the nominal burns, the per-burn dispersion and every member's values after
    each burn, the chain's budget at the first ignition, and the orbit at the end of the run: the members flown
    on after the last burn to the scenario's revolutions (``firing.campaign_coast``); ``summary`` reprints it,
    ``plot`` draws it.
    """
    import dataclasses
    import sys

    from ..firing.campaign import parse_campaign
    from ..firing.campaign_coast import coast_after_burns, coast_tables
    from ..firing.campaign_run import members_to_fly, run_campaign, run_tables
    from ..montecarlo.propagation import load_montecarlo_scenario
    from ..outputs.campaign_report import campaign_plan_text, write_campaign_plots
    from ..scenarios.build import build_setup
    from ..store.campaign_file import write_campaign_plan

    for name in _NOT_FOR_CAMPAIGNS:
        if getattr(args, name, None):
            raise ValueError(f"--{name.replace('_', '-')}: scenario {scenario.name!r} has [[apogee_burn]] tables; "
                             "its Monte Carlo flies every member from the epoch through the burns, in one process")
    if args.samples < 2:
        raise ValueError(f"--samples must be an integer >= 2 for the campaign Monte Carlo, got {args.samples}")
    dispersions = None
    if args.dispersions:
        scenario, dispersions, _, _, _ = load_montecarlo_scenario(args.scenario, dispersions_file=args.dispersions)
    setup = build_setup(scenario)
    with progress_bar(members_to_fly(scenario, args.samples), args.quiet, "montecarlo") as bar:
        run = run_campaign(scenario, setup, parse_campaign(scenario), n_members=args.samples, seed=args.seed,
                           dispersions=dispersions, progress=bar.update)
    mc = run.mc
    tables = run_tables(run, scenario)
    tables = dataclasses.replace(tables, header={**tables.header, "command": "montecarlo"})
    coast = coast_after_burns(mc, setup, scenario, dispersions=dispersions)
    if coast is not None:
        row, columns = coast_tables(coast)
        tables = dataclasses.replace(tables, coast=row, coast_members=columns)
    write_campaign_plan(args.output, tables, overwrite=args.overwrite)
    if mc.not_dispersed:
        print(f"gtoattitude montecarlo: warning: the campaign Monte Carlo does not apply [dispersions] "
              f"{', '.join(mc.not_dispersed)}", file=sys.stderr)
    print_with_plots(lambda plots: campaign_plan_text(tables) + "\n" + "".join(f"wrote {p}\n"
                                                                             for p in (plots or {}).values()),
                     lambda: write_campaign_plots(tables, args.plots, overwrite=args.overwrite) if args.plots else {})
    if not args.quiet:
        print(f"wrote {args.output}; `gtoattitude summary {args.output}` reprints it")
    return 0


def print_with_plots(text, plots, *, report=None) -> None:
    """Print ``text(plots())`` (and write it to ``report``); if the plots fail, ``text(None)`` first, then re-raise.

    The summary of a finished run is never lost to a plotting error.
    """
    try:
        written = plots()
    except BaseException:
        _emit(text(None), report)
        raise
    _emit(text(written), report)


def _emit(text: str, report) -> None:
    if report:
        from ..store.paths import write_text_atomic

        write_text_atomic(report, text)
    print(text, end="", flush=True)
