"""``gtoattitude propagate SCENARIO``: run the revolution loop and write an HDF5 run file."""

from __future__ import annotations

import argparse
import contextlib
import sys

from ._options import SEED_HELP
from ._products import add_product_options


def register(subparsers) -> None:
    """Add the ``propagate`` command."""
    p = subparsers.add_parser(
        "propagate",
        help="propagate a scenario over perigee passes and write an HDF5 run file",
        description="Propagate the spin axis of a scenario's satellite pass by pass (FMF kick at each "
                    "perigee) and write the history to an HDF5 file (layout: docs/hdf5-layout.md).",
    )
    p.add_argument("scenario", help="built-in scenario name (see `gtoattitude scenarios`) or path to a .toml file")
    p.add_argument("-o", "--output", help="output HDF5 file (default <scenario name>-propagate.h5)")
    p.add_argument("--revolutions", type=int, help="number of perigee passes (default: the scenario's)")
    p.add_argument("--samples", type=int, default=1,
                   help="ensemble size: identical initial states, differing by the scenario's density "
                        "variability (default 1)")
    p.add_argument("--seed", type=int, help=f"{SEED_HELP} (the density variability's draws)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace an existing output file (and start again over an interrupted run's partial file)")
    p.add_argument("--resume", action="store_true",
                   help="continue the interrupted run that left OUTPUT.partial (same scenario, seed, "
                        "--samples and --revolutions)")
    p.add_argument("--burns-csv", metavar="FILE",
                   help="for a scenario with [[apogee_burn]] tables: also write the burns flown to this CSV (one row "
                        "a burn: ignition and cut-off UTC, duration, thrust RA/Dec EME2000, Delta v, propellant, "
                        "post-burn orbit; the columns of the run file's burn_* attributes)")
    p.add_argument("--record", metavar="FIELD,...",
                   help="per-pass fields to write (propagator/loop/records.py RECORD_FIELDS; 'default' and 'all' "
                        "stand for those sets; epoch and status always). Default: every field for one satellite; "
                        "for an ensemble what summary and plot need: altitude, density, delta_z_norm, "
                        "spin_axis_after, sun_aspect, angular_momentum (overrides [propagation] record)")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no final line")
    add_product_options(p)
    p.set_defaults(func=run, compiles=True)


@contextlib.contextmanager
def _progress_bar(total: int, name: str, *, quiet: bool):
    """A bar of passes on stderr (``cli/_progress.bar``), shown for runs over a second; yields its update."""
    from ._progress import bar

    with bar(total, name, unit="pass", quiet=quiet) as b:
        yield b.update


PRODUCT_FIELDS = {"oem": ("mean_elements",), "opm": ("mean_elements",),
                  "aem": ("spin_axis_before", "spin_axis_after", "angular_momentum")}
"""The recorded fields each operational product is made from (added to ``--record``)."""


def _record(args, scenario, setup, products) -> list[str]:
    """The fields to record: ``--record``, else ``[propagation] record``, else the default; plus the products' needs."""
    from ..propagator.loop.records import record_fields

    if args.record is not None:
        requested, option = [n for n in args.record.split(",") if n.strip()], "--record"
    else:
        requested = None if scenario.propagation is None else scenario.propagation.record
        requested, option = (None if requested is None else list(requested)), scenario.where("propagation.record")
    names = record_fields(requested, n_members=args.samples, torques=setup.model.torques is not None, option=option)
    extra = [f for product in products["paths"] for f in PRODUCT_FIELDS.get(product, ()) if f not in names]
    return record_fields(names + extra, n_members=args.samples, torques=setup.model.torques is not None,
                         option=option) if extra else names


def _record_bytes(names) -> int:
    """Bytes per member and pass of the fields ``names``."""
    import numpy as np

    from ..propagator.loop.records import RECORD_FIELDS

    return sum(np.dtype(RECORD_FIELDS[n].dtype).itemsize * int(np.prod(RECORD_FIELDS[n].shape)) for n in names)


def _member_pass_bytes(names) -> int:
    """``_options.MEMBER_PASS_BYTES`` (measured with every field) scaled with the bytes recorded."""
    from ..propagator.loop.records import RECORD_FIELDS
    from ._options import MEMBER_PASS_BYTES

    return -(-MEMBER_PASS_BYTES * _record_bytes(names) // _record_bytes(RECORD_FIELDS))


def _print_written(output, run_arrays, written) -> None:
    """The closing lines: the run file with its size and members still active, then each product."""
    print(f"wrote {output}: {run_arrays.n_passes} passes x {run_arrays.n_members} member(s), "
          f"{int((run_arrays.final['status'] == 0).sum())} still active; `gtoattitude summary {output}` "
          "for the numbers")
    for path in written:
        print(f"wrote {path}")


def _print_manoeuvres(chain) -> None:
    """One line per manoeuvre ``chain`` (``firing.run_chain.ManoeuvreChain``) flew."""
    import numpy as np

    for k, (apogee, _, impulse) in enumerate(chain.stages):
        pushed = ("its pulses' Delta v not applied to the orbit (no mass: [spacecraft] wet_mass_kg or "
                  "[attitude] mass_kg)") if impulse is None else \
            f"Delta v {np.linalg.norm(impulse[1]):.4f} m/s applied to the orbit at {str(impulse[0])[:23]} UTC"
        print(f"applied the [[manoeuvre]] at apogee {apogee}: {chain.attrs['manoeuvre_n_pulses'][k]} "
              f"pulses, {chain.attrs['manoeuvre_delta_z_deg'][k]:.4f} deg planned, "
              f"{chain.attrs['manoeuvre_propellant_kg'][k]:.3f} kg; {pushed}")


def _run_campaign(args, scenario, setup, campaign, output, seed: int, products: dict, record) -> int:
    """Fly the chain and the nominal campaign's burns (``firing.campaign.fly_campaign``), write the run and products,
    print them."""
    from ..firing.campaign import burn_attributes, fly_campaign
    from ..firing.propellant import propellant_budget
    from ..firing.run_chain import campaign_run_chain
    from ..outputs.campaign_report import campaign_lines
    from ..store.run_file import RunArrays, write_run
    from ..firing.commands import campaign_burn_records
    from ..store.csv_tables import write_burns_csv
    from ._options import check_memory
    from ._products import write_campaign_products

    chain, nominal = campaign_run_chain(scenario, setup, campaign)  # plan's chain and the burns solved after it
    check_memory(setup.n_revolutions, args.samples, member_pass_bytes=_member_pass_bytes(record))
    with _progress_bar(setup.n_revolutions, scenario.name, quiet=args.quiet) as update:
        flown = fly_campaign(campaign, setup, n_members=args.samples, seed=seed, progress=update, record=record,
                             plan=nominal, manoeuvres=chain.stages)
    run_arrays = RunArrays.from_history(flown.history)
    write_run(output, run_arrays, scenario_text=scenario.text, scenario_name=scenario.name,
              scenario_source=scenario.source, seed=seed, overwrite=args.overwrite,
              extra_attrs=chain.attrs | burn_attributes(flown.plan, flown.n_flown))
    if args.burns_csv and flown.n_flown:
        write_burns_csv(args.burns_csv, campaign_burn_records(flown.plan.records[:flown.n_flown]))
    written = write_campaign_products(products, scenario, setup, run_arrays, flown, campaign.engine, chain.plans)
    if not args.quiet:
        _print_manoeuvres(chain)
        if scenario.determinations:
            print("the manoeuvres after a [[determination]] fly their nominal commands (open loop); `plan` plans "
                  "them member by member from each member's determined axis (closed loop)")
        print(f"{len(flown.plan.records)} apogee-engine burns (nominal plan, flown by every member; post-burn orbit "
              "osculating at cut-off, EME2000):")
        for line in campaign_lines([r.as_row() for r in flown.plan.records]):
            print(line)
        print(propellant_budget(chain.plans, flown.plan.records, scenario.records).line())
        if flown.n_flown < len(flown.plan.records):
            later = flown.plan.records[flown.n_flown]
            print(f"burns {flown.n_flown + 1} to {len(flown.plan.records)} lie beyond the run's {setup.n_revolutions} "
                  f"passes and were not flown (burn {later.index + 1} follows pass {later.passes_before}; "
                  f"--revolutions {flown.plan.records[-1].passes_before + 1} flies them all)")
        _print_written(output, run_arrays, written)
    return 0


def run(args: argparse.Namespace) -> int:
    """Validate everything, propagate (checkpointing chunks, ``store.run_resume``), write; returns the exit code."""
    import numpy as np

    from ..firing.campaign import parse_campaign
    from ..firing.run_chain import run_chain
    from ..scenarios.build import build_setup
    from ..scenarios.loader import load_scenario
    from ..store.paths import check_output
    from ..store.run_resume import RunInterrupted, open_partial, plan_run, propagate_run, run_seed
    from ._options import check_memory, check_seed, default_output
    from ._products import check_campaign_products, check_product_options, write_products

    if args.revolutions is not None and args.revolutions < 0:
        raise ValueError(f"--revolutions must be >= 0, got {args.revolutions}")
    if args.samples < 1:
        raise ValueError(f"--samples must be >= 1, got {args.samples}")
    check_seed(args.seed)
    scenario = load_scenario(args.scenario)
    output = check_output(args.output or default_output(scenario.name, "propagate"), overwrite=args.overwrite,
                          option="-o", suffixes=(".h5",))
    if args.burns_csv:
        check_output(args.burns_csv, overwrite=args.overwrite, option="--burns-csv", suffixes=(".csv",))
    found = open_partial(output, resume=args.resume, overwrite=args.overwrite)  # before the work: a stale one
    setup = build_setup(scenario, n_revolutions=args.revolutions)
    products = check_product_options(args, scenario, np.datetime64(setup.elements.epoch, "ns"))
    for message in setup.warnings:  # e.g. a minor-axis spinner's flat-spin risk
        print(f"gtoattitude propagate: warning: {message}", file=sys.stderr)
    campaign = parse_campaign(scenario)
    if campaign is None and args.burns_csv:
        raise ValueError(f"--burns-csv: scenario {scenario.name!r} has no [[apogee_burn]] tables")
    if campaign is not None and args.resume:
        raise ValueError(f"--resume: a scenario with [[apogee_burn]] ({scenario.name}) runs in one piece and leaves "
                         "no partial file to resume; run it again")
    if campaign is not None:
        check_campaign_products(products, args, scenario)
    record = _record(args, scenario, setup, products)
    if campaign is not None:
        return _run_campaign(args, scenario, setup, campaign, output, run_seed(args.seed, found), products, record)
    chain = run_chain(scenario, setup)
    # the chunks are joined in memory before writing
    check_memory(setup.n_revolutions, args.samples, member_pass_bytes=_member_pass_bytes(record))
    plan = plan_run(output, scenario_text=scenario.text, scenario_name=scenario.name, n_members=args.samples,
                    n_revolutions=setup.n_revolutions, seed=args.seed, record=record, resume=args.resume,
                    overwrite=args.overwrite, found=found)
    try:
        with _progress_bar(setup.n_revolutions * plan.n_chunks, scenario.name, quiet=args.quiet) as update:
            run_arrays = propagate_run(setup, output, plan, scenario_text=scenario.text, scenario_name=scenario.name,
                                       scenario_source=scenario.source, n_members=args.samples, record=record,
                                       manoeuvres=chain.stages, extra_attrs=chain.attrs, overwrite=args.overwrite,
                                       progress=update)
    except RunInterrupted as stop:
        print(f"gtoattitude propagate: {stop}", file=sys.stderr)
        return 130
    written = write_products(products, scenario, setup, run_arrays, chain.plans)
    if not args.quiet:
        _print_manoeuvres(chain)
        if chain.stages:
            print(chain.budget.line())
        _print_written(output, run_arrays, written)
    return 0
