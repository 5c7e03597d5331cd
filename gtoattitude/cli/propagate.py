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


_CHUNK_MEMBER_PASSES = 200_000
"""Member-passes per chunk: bounds the per-pass temporaries, paces the progress bar and the checkpoints."""


PRODUCT_FIELDS = {"oem": ("mean_elements",), "opm": ("mean_elements",),
                  "aem": ("spin_axis_before", "spin_axis_after", "angular_momentum")}
"""The recorded fields each operational product is made from (added to ``--record``)."""


def _record(args, scenario, setup, products) -> list[str]:
    """The fields to record: ``--record``, else ``[propagation] record``, else the default; plus the products' needs."""
    from ..propagator.loop.records import record_fields

    if args.record is not None:
        requested, option = [n for n in args.record.split(",") if n.strip()], "--record"
    else:
        requested, option = scenario.values["propagation"].get("record"), scenario.where("propagation.record")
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


def _run_header(scenario, seed: int, n_members: int, n_revolutions: int, chunk: int, record=()) -> dict:
    """What must match for ``--resume`` to continue a partial file."""
    import hashlib

    from .. import __version__

    return {"scenario_sha256": hashlib.sha256(scenario.text.encode()).hexdigest(), "scenario_name": scenario.name,
            "seed": seed, "n_members": n_members, "n_revolutions": n_revolutions, "chunk_members": chunk,
            "record": list(record), "gtoattitude_version": __version__}


def _check_same_run(partial, found: dict, wanted: dict) -> None:
    for key, what in (("scenario_sha256", "scenario text"), ("seed", "--seed"), ("n_members", "--samples"),
                      ("n_revolutions", "--revolutions"), ("chunk_members", "chunk size"), ("record", "--record"),
                      ("gtoattitude_version", "gtoattitude version")):
        if found.get(key) != wanted[key]:
            detail = (f"scenario {found.get('scenario_name')!r} with another TOML text" if key == "scenario_sha256"
                      else f"{what} {found.get(key)!r}, not {wanted[key]!r}")
            raise ValueError(f"cannot resume {partial}: it belongs to another run ({detail}); use the original "
                             "settings, or --overwrite to start again")


def _open_partial(partial, args):
    """The partial file to continue (``--resume``), or None; refuses a stale one without --overwrite."""
    from ..store.run_file import read_partial

    if args.resume:
        if not partial.exists():
            raise FileNotFoundError(f"nothing to resume: there is no {partial}")
        return read_partial(partial)
    if partial.exists() and not args.overwrite:
        raise FileExistsError(f"an interrupted run left {partial}; pass --resume to continue it or --overwrite "
                              "to start again")
    return None


def _scenario_manoeuvres(scenario, n_revolutions: int) -> tuple:
    """``(manoeuvres, attrs, plans)``: the scenario's ``[[manoeuvre]]`` chain for ``propagate_chunks``, its root
    attributes and its ``ManoeuvrePlan`` records.

    ``((), {}, ())`` without one.  The sequences are the nominal ones of ``plan``/``montecarlo``
    (``firing.operations.nominal_manoeuvres``); each attribute holds one entry per manoeuvre.  With a
    mass (``firing.commands.manoeuvre_mass``) each entry carries the impulse of its pulses for the orbit.
    """
    tables = scenario.values.get("manoeuvre")
    if not tables:
        return (), {}, ()
    import numpy as np

    from ..models.vectors import radec_from_unit
    from ..firing.operations import nominal_manoeuvres  # scipy.stats with it: only when there is one
    from ..firing.commands import manoeuvre_mass
    from ..firing.propellant import manoeuvre_impulses, propellant_budget

    for k, table in enumerate(tables):
        apogee = table["apogee"]
        if apogee >= n_revolutions:
            raise ValueError(f"{scenario.where(f'manoeuvre[{k}].apogee')}: apogee {apogee} lies at or beyond the end "
                             f"of the run (revolutions = {n_revolutions}); the manoeuvre needs revolutions >= "
                             f"{apogee + 1}")
    chain = nominal_manoeuvres(scenario)
    impulses = manoeuvre_impulses([m for m, _ in chain], manoeuvre_mass(scenario.values)) or (None,) * len(chain)
    ends = [radec_from_unit(m.sequence.axes[-1]) for m, _ in chain]
    attrs = {"manoeuvre_apogee": np.array([m.event.apogee for m, _ in chain]),
             "manoeuvre_path": [m.sequence.path for m, _ in chain],
             "manoeuvre_n_pulses": np.array([m.sequence.n_pulses for m, _ in chain]),
             "manoeuvre_delta_z_deg": np.degrees([m.sequence.length for m, _ in chain]),
             "manoeuvre_end_ra_deg": np.degrees([ra for ra, _ in ends]),
             "manoeuvre_end_dec_deg": np.degrees([dec for _, dec in ends]),
             "manoeuvre_epoch": [str(np.datetime_as_string(m.epoch, unit="ms")) for m, _ in chain],
             "manoeuvre_propellant_kg": np.array([m.sequence.propellant for m, _ in chain])}
    budget = propellant_budget([m for m, _ in chain], (), scenario.values)
    attrs["propellant_total_kg"] = budget.total
    if budget.margin is not None:
        attrs["propellant_margin_kg"] = budget.margin
    if impulses[0] is not None:  # a mass is known: the pulses' Delta v is applied to the orbit
        attrs["manoeuvre_delta_v_m_s"] = np.array([dv for _, dv in impulses])
        attrs["manoeuvre_impulse_epoch"] = [str(np.datetime_as_string(t, unit="ns")) for t, _ in impulses]
    return (tuple((m.event.apogee, move, impulse) for (m, move), impulse in zip(chain, impulses)), attrs,
            tuple(m for m, _ in chain))


def _print_written(output, run_arrays, written) -> None:
    """The closing lines: the run file with its size and members still active, then each product."""
    print(f"wrote {output}: {run_arrays.n_passes} passes x {run_arrays.n_members} member(s), "
          f"{int((run_arrays.final['status'] == 0).sum())} still active; `gtoattitude summary {output}` "
          "for the numbers")
    for path in written:
        print(f"wrote {path}")


def _run_campaign(args, scenario, setup, campaign, output, seed: int, products: dict, record) -> int:
    """Fly the nominal campaign's burns (``firing.campaign.fly_campaign``), write the run and products, print them."""
    from ..firing.campaign import burn_attributes, fly_campaign
    from ..firing.propellant import propellant_budget
    from ..outputs.campaign_report import campaign_lines
    from ..store.run_file import RunArrays, write_run
    from ..firing.commands import campaign_burn_records
    from ..store.csv_tables import write_burns_csv
    from ._options import check_memory
    from ._products import write_campaign_products

    check_memory(setup.n_revolutions, args.samples, member_pass_bytes=_member_pass_bytes(record))
    with _progress_bar(setup.n_revolutions, scenario.name, quiet=args.quiet) as update:
        flown = fly_campaign(campaign, setup, n_members=args.samples, seed=seed, progress=update, record=record)
    run_arrays = RunArrays.from_history(flown.history)
    write_run(output, run_arrays, scenario_text=scenario.text, scenario_name=scenario.name,
              scenario_source=scenario.source, seed=seed, overwrite=args.overwrite,
              extra_attrs=burn_attributes(flown.plan, flown.n_flown))
    if args.burns_csv and flown.n_flown:
        write_burns_csv(args.burns_csv, campaign_burn_records(flown.plan.records[:flown.n_flown]))
    written = write_campaign_products(products, scenario, setup, run_arrays, flown, campaign.engine)
    if not args.quiet:
        print(f"{len(flown.plan.records)} apogee-engine burns (nominal plan, flown by every member; post-burn orbit "
              "osculating at cut-off, EME2000):")
        for line in campaign_lines([r.as_row() for r in flown.plan.records]):
            print(line)
        print(propellant_budget((), flown.plan.records, scenario.values).line())
        if flown.n_flown < len(flown.plan.records):
            later = flown.plan.records[flown.n_flown]
            print(f"burns {flown.n_flown + 1} to {len(flown.plan.records)} lie beyond the run's {setup.n_revolutions} "
                  f"passes and were not flown (burn {later.index + 1} follows pass {later.passes_before}; "
                  f"--revolutions {flown.plan.records[-1].passes_before + 1} flies them all)")
        _print_written(output, run_arrays, written)
    return 0


def run(args: argparse.Namespace) -> int:
    """Validate everything, propagate (checkpointing chunks), write atomically; returns the exit code."""
    import numpy as np

    from ..firing.propellant import propellant_budget
    from ..store.checkpoint import partial_path
    from ..store.paths import check_output
    from ..store.run_file import RunArrays, append_chunk, create_partial, write_run
    from ..scenarios.build import BLOCK_MEMBERS, build_setup, propagate_chunks
    from ..scenarios.loader import load_scenario
    from ._options import check_memory, check_seed, default_output, run_seed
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
    partial = partial_path(output)
    found = _open_partial(partial, args)
    setup = build_setup(scenario, n_revolutions=args.revolutions)
    products = check_product_options(args, scenario, np.datetime64(setup.elements.epoch, "ns"))
    for message in setup.warnings:  # e.g. a minor-axis spinner's flat-spin risk
        print(f"gtoattitude propagate: warning: {message}", file=sys.stderr)
    from ..firing.campaign import parse_campaign

    campaign = parse_campaign(scenario)
    if campaign is None and args.burns_csv:
        raise ValueError(f"--burns-csv: scenario {scenario.name!r} has no [[apogee_burn]] tables")
    if campaign is not None and args.resume:
        raise ValueError(f"--resume: a scenario with [[apogee_burn]] ({scenario.name}) runs in one piece and leaves "
                         "no partial file to resume; run it again")
    if campaign is not None:
        check_campaign_products(products, args, scenario)
    record = _record(args, scenario, setup, products)
    manoeuvres, manoeuvre_attrs, plans = _scenario_manoeuvres(scenario, setup.n_revolutions)
    seed = run_seed(args.seed, None if found is None else found.header.get("seed"))
    if campaign is not None:
        return _run_campaign(args, scenario, setup, campaign, output, seed, products, record)
    chunk = max(BLOCK_MEMBERS,
                (_CHUNK_MEMBER_PASSES // max(setup.n_revolutions, 1)) // BLOCK_MEMBERS * BLOCK_MEMBERS)
    n_chunks = -(-args.samples // chunk)
    # the chunks are joined in memory before writing
    check_memory(setup.n_revolutions, args.samples, member_pass_bytes=_member_pass_bytes(record))
    header = _run_header(scenario, seed, args.samples, setup.n_revolutions, chunk, record)
    if found is not None:
        _check_same_run(partial, found.header, header)
    # one-chunk runs have nothing to checkpoint: no partial file
    checkpoint = found or (create_partial(partial, header) if n_chunks > 1 else None)
    parts = list(checkpoint.chunks) if checkpoint else []
    try:
        with _progress_bar(setup.n_revolutions * n_chunks, scenario.name, quiet=args.quiet) as update:
            update(setup.n_revolutions * len(parts))
            for history in propagate_chunks(setup, n_members=args.samples, seed=seed, chunk_members=chunk,
                                            progress=update, first_chunk=len(parts), manoeuvres=manoeuvres,
                                            record=record):
                parts.append(RunArrays.from_history(history))
                if checkpoint:
                    checkpoint = append_chunk(checkpoint, parts[-1])
        run_arrays = RunArrays.concatenate(parts)
        write_run(output, run_arrays, scenario_text=scenario.text, scenario_name=scenario.name,
                  scenario_source=scenario.source, seed=seed, overwrite=args.overwrite, extra_attrs=manoeuvre_attrs)
    except KeyboardInterrupt:
        if not checkpoint:
            raise
        print(f"gtoattitude propagate: interrupted; {len(checkpoint.chunks)} of {n_chunks} chunks are saved in "
              f"{partial}; run the same command with --resume to continue", file=sys.stderr)
        return 130
    partial.unlink(missing_ok=True)  # done (with --overwrite, also a stale one of a one-chunk run)
    written = write_products(products, scenario, setup, run_arrays, plans)
    if not args.quiet:
        for k, (apogee, _, impulse) in enumerate(manoeuvres):
            pushed = ("its pulses' Delta v not applied to the orbit (no mass: [spacecraft] wet_mass_kg or "
                      "[attitude] mass_kg)") if impulse is None else \
                f"Delta v {np.linalg.norm(impulse[1]):.4f} m/s applied to the orbit at {str(impulse[0])[:23]} UTC"
            print(f"applied the [[manoeuvre]] at apogee {apogee}: {manoeuvre_attrs['manoeuvre_n_pulses'][k]} "
                  f"pulses, {manoeuvre_attrs['manoeuvre_delta_z_deg'][k]:.4f} deg planned, "
                  f"{manoeuvre_attrs['manoeuvre_propellant_kg'][k]:.3f} kg; {pushed}")
        if manoeuvres:
            print(propellant_budget(plans, (), scenario.values).line())
        _print_written(output, run_arrays, written)
    return 0
