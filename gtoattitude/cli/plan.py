"""``gtoattitude plan``: apogee-motor-firing attitude plan (pre-bias, dispersion, sensitivity), GO/NO-GO.

A scenario with ``[[apogee_burn]]`` tables is planned as a transfer campaign instead
(``firing/campaign_plan.py``: the nominal burns and their Monte Carlo; the plan file of
``store/campaign_file.py``; the checks over each ``[[manoeuvre]]``'s window and each burn's
flown with the thrust, ``firing/campaign_constraints.py``).

Exit codes: 0 GO (or ``--report-only``), 3 NO-GO (a constraint of ``firing/constraints.py``
violated somewhere in a manoeuvre's, the burn's or a campaign burn's window), 2 bad input.
"""

from __future__ import annotations


from .montecarlo import (
    add_run_options,
    check_run_memory,
    check_run_outputs,
    open_engine,
    print_with_plots,
    progress_bar,
    resume_hint,
)


def register(subparsers) -> None:
    """Add the ``plan`` sub-command."""
    parser = subparsers.add_parser(
        "plan", help="firing attitude plan: pre-bias, dispersion ellipses, 99 %% cone, sensitivity",
        description="Find the initial attitude whose nominal propagation reaches the target at the firing apogee, "
                    "run the Monte Carlo from it, and report the predicted attitude, its dispersion ellipses, the "
                    "99 % pointing-error cone and which dispersed input drives it. A scenario with [[apogee_burn]] "
                    "tables is planned as a campaign: its nominal burns and a Monte Carlo through them (per-burn "
                    "pointing budget, Delta v and orbit dispersion, the final orbit's); --samples members (default "
                    "20000; 2048 take ~30 s for spinner-leop), --seed, --dispersions, -o, --plots, "
                    "--burns-csv, --report (FILE.txt, or FILE.html: the campaign's decision sheet), --report-only and "
                    "--ccsds-dir (campaign.opm: the initial state and a maneuver block a burn; burns.csv) and --initial-from "
                    "(the rest of the campaign from a determined axis: the manoeuvres before the estimate flown, the "
                    "ones after it and the burns planned from it) apply, "
                    "--sensitivity-samples, --chunk-size and --block-size do not; each burn's window is checked on "
                    "the trajectory flown with the thrust (GO/NO-GO, exit code 3 on NO-GO).",
    )
    add_run_options(parser, command="plan", default_samples=20000)
    when = parser.add_mutually_exclusive_group()
    when.add_argument("--firing-apogee", type=int, metavar="N", help="fire at the apogee after N perigee passes")
    when.add_argument("--firing-epoch", metavar="UTC", help="fire at this epoch (ISO, UTC): the apogee after the "
                      "last nominal perigee pass before it")
    parser.add_argument("--target-ra-deg", type=float, help="target right ascension of the spin axis, deg")
    parser.add_argument("--target-dec-deg", type=float, help="target declination of the spin axis, deg")
    parser.add_argument("--no-prebias", action="store_true",
                        help="run the Monte Carlo from the scenario's initial attitude (the pre-bias is still reported)")
    parser.add_argument("--sensitivity-samples", type=int, default=4096,
                        help="samples of each one-at-a-time sensitivity run (0: none; default 4096)")
    parser.add_argument("--report", metavar="FILE", help="also write the summary to FILE (FILE.html: the one-page "
                        "decision sheet, self-contained)")
    parser.add_argument("--initial-from", metavar="RESULT_H5", help="initial attitude (axis, 2x2 covariance, FMF "
                        "scale factor) from a filter or batch file: its last estimate before the manoeuvre or firing; "
                        "for a campaign its last estimate, between the epoch and the first burn")
    parser.add_argument("--filter-method", choices=("ekf", "ukf"), help="which estimate of a filter file's --initial-from (default "
                        "ukf if present)")
    parser.add_argument("--ccsds", metavar="FILE.xml", help="write the target attitude as a CCSDS APM (FILE.xml: "
                        "XML, else KVN)")
    parser.add_argument("--ccsds-dir", metavar="DIR", help="write the CCSDS products into the existing folder DIR: "
                        "target.apm, firing.opm (maneuver blocks), before-firing.oem, after-firing.oem, pulses.csv, "
                        "burns.csv (docs/products.md); for a campaign: campaign.opm and burns.csv")
    parser.add_argument("--burns-csv", metavar="FILE", help="for a scenario with [[apogee_burn]] tables: also write "
                        "the nominal burns to this CSV (one row a burn: ignition and cut-off UTC, duration, thrust "
                        "RA/Dec EME2000, Delta v, propellant, post-burn orbit)")
    parser.add_argument("--report-only", action="store_true",
                        help="exit 0 on NO-GO too (default: exit code 3 when a constraint is violated)")
    parser.set_defaults(func=run, compiles=True)


def _firing(args, table) -> dict:
    """Firing apogee / epoch and target (rad) from the options, falling back on the scenario's [firing] record.

    ``table`` is the ``[firing]`` record (SI, checked by the scenario schema); the options are checked here and
    their degrees converted.
    """
    import numpy as np

    if args.target_dec_deg is not None and not -90.0 <= args.target_dec_deg <= 90.0:
        raise ValueError(f"--target-dec-deg must be in [-90, 90] deg, got {args.target_dec_deg!r}")
    out = {
        "apogee": args.firing_apogee if args.firing_apogee is not None or args.firing_epoch else table.apogee,
        "epoch": args.firing_epoch if args.firing_epoch or args.firing_apogee is not None else table.epoch,
        "ra": float(np.radians(args.target_ra_deg)) if args.target_ra_deg is not None else table.target_ra,
        "dec": float(np.radians(args.target_dec_deg)) if args.target_dec_deg is not None else table.target_dec,
        "inclination": table.target_inclination,
    }
    if out["apogee"] is None and out["epoch"] is None:
        raise ValueError("give --firing-apogee N or --firing-epoch UTC (or [firing] apogee in the scenario)")
    if (out["ra"] is None or out["dec"] is None) and out["inclination"] is None:
        raise ValueError("give --target-ra-deg and --target-dec-deg (or [firing] target_ra_deg/target_dec_deg, "
                         "or a target orbit [firing] target_inclination_deg)")
    if out["apogee"] is not None and (isinstance(out["apogee"], bool) or not isinstance(out["apogee"], int)
                                      or out["apogee"] < 1):
        raise ValueError(f"--firing-apogee must be an integer >= 1, got {out['apogee']!r}")
    return out


def run(args) -> int:
    """Plan the firing and print the one-page summary."""
    import dataclasses

    import numpy as np

    from ..models.vectors import unit_from_radec
    from ..firing.firing_target import firing_extras
    from ..firing.operations import plan_operations
    from ..firing.plan_file import plan_or_partial, save_plan
    from ..firing.commands import MASS_SOURCES, manoeuvre_mass
    from ..firing.propellant import propellant_budget
    from ..firing.products import plan_product_paths, write_plan_products
    from ..scenarios.loader import load_scenario
    from ..montecarlo.propagation import problem_from_scenario
    from ..outputs.plan_report import format_plan, write_plan_plots

    if args.sensitivity_samples < 0:
        raise ValueError(f"--sensitivity-samples must be >= 0, got {args.sensitivity_samples}")
    check_run_outputs(args, (("--report", args.report, (".txt", ".html", ".htm")), ("--ccsds", args.ccsds, (".xml",)),
                             ("--burns-csv", args.burns_csv, (".csv",))))
    scenario = load_scenario(args.scenario)
    if scenario.apogee_burns:
        return _run_campaign(args, scenario)
    if args.burns_csv:
        raise ValueError(f"--burns-csv: scenario {scenario.name!r} has no [[apogee_burn]] tables (--ccsds-dir writes "
                         "the [firing] burn's burns.csv)")
    common = dict(n_samples=args.samples, seed=args.seed, chunk_size=args.chunk_size, block_size=args.block_size,
                  dispersions_file=args.dispersions)
    problem, table = problem_from_scenario(args.scenario, **common)
    firing = _firing(args, table)
    apogee = firing["apogee"]
    if apogee is None:
        try:
            epoch = np.datetime64(str(firing["epoch"]).replace("Z", ""), "ns")
        except ValueError:
            raise ValueError(f"--firing-epoch must be an ISO UTC date-time, got {firing['epoch']!r}") from None
        apogee = problem.model.passes_before(epoch)
        if apogee < 1:
            raise ValueError(f"no perigee pass before the firing epoch {firing['epoch']}")
    if apogee > problem.model.n_revolutions:
        raise ValueError(f"firing apogee {apogee} is beyond the propagation: scenario {problem.model.label} "
                         f"propagates {problem.model.n_revolutions} revolutions (raise propagation.revolutions)")
    problem = dataclasses.replace(problem, model=problem.model.with_revolutions(apogee))
    check_run_memory(args, apogee)
    target = None if firing["ra"] is None else unit_from_radec(firing["ra"], firing["dec"])
    amf, limits = firing_extras(table)
    html = bool(args.report) and str(args.report).lower().endswith((".html", ".htm"))
    tables = scenario.records
    products = plan_product_paths(args.ccsds_dir, manoeuvres=bool(tables.manoeuvres),
                                  amf=firing["inclination"] is not None, overwrite=args.overwrite) \
        if args.ccsds_dir else {}
    if products and tables.manoeuvres and manoeuvre_mass(tables) is None:
        raise ValueError(f"--ccsds-dir with [[manoeuvre]] needs the satellite mass: {MASS_SOURCES}")
    total = args.samples + (args.sensitivity_samples * len(problem.spec.names) if args.sensitivity_samples else 0)
    with open_engine(args) as engine, progress_bar(total, args.quiet, "plan") as bar, resume_hint(args.output), \
            plan_or_partial(args.output):
        plan = plan_operations(problem, target, args.output, estimate_file=args.initial_from,
                               filter_method=args.filter_method, amf_target=amf, sun_aspect_limits=limits,
                               engine=engine, apply_prebias=not args.no_prebias, sensitivity_samples=args.sensitivity_samples,
                               resume=args.resume, overwrite=args.overwrite, progress=bar.update)
        description = engine.description
        save_plan(plan)
    if html:
        from ..firing.timeline import plan_timeline
        from ..outputs.decision_sheet import write_decision_sheet

        write_decision_sheet(plan, args.report, timeline=plan_timeline(scenario, plan.constraints.events[-1].end))
    if args.ccsds:
        from ..store.ccsds import SpaceObject
        from ..store.ccsds_apm import write_target_apm

        write_target_apm(args.ccsds, plan.target, epoch=plan.firing_epoch, space_object=SpaceObject.from_scenario(tables),
                         spin_rate=tables.attitude.spin_rate, covariance=plan.stats.covariance)
    if products:
        write_plan_products(products, plan, problem.model, tables)
    print_with_plots(lambda plots: format_plan(plan, engine=description, plots=plots),
                     lambda: write_plan_plots(plan, args.plots) if args.plots else None,
                     report=None if html else args.report)
    if not args.quiet:
        if plan.manoeuvres:
            print(propellant_budget(plan.manoeuvres, (), tables).line())
        for path in [p for p in (args.report, args.ccsds) if p] + list(products.values()):
            print(f"wrote {path}")
    return no_go_exit(plan.constraints, args.report_only)


_NOT_FOR_CAMPAIGNS = ("firing_apogee", "firing_epoch", "target_ra_deg", "target_dec_deg", "ccsds", "workers",
                      "dask_local", "scheduler")
"""Options of the single-firing plan a campaign plan refuses (its burns and targets are the scenario's)."""


def _run_campaign(args, scenario) -> int:
    """Plan the scenario's transfer campaign (``firing.campaign_run``: from the epoch, or with ``--initial-from``
    from a determined axis, ``firing.chain_restart``), check each burn's window (``firing.campaign_constraints``),
    store it, print it; exit code 3 on NO-GO (``--report-only``: 0)."""
    import dataclasses

    from ..firing.campaign import parse_campaign
    from ..firing.campaign_constraints import admissible_rows, campaign_constraints, constraint_rows
    from ..firing.campaign_plan import write_plan_opm
    from ..firing.campaign_run import members_to_fly, run_campaign, run_tables
    from ..firing.commands import campaign_burn_records
    from ..firing.propellant import propellant_budget
    from ..montecarlo.propagation import load_montecarlo_scenario
    from ..outputs.campaign_report import campaign_plan_text, write_campaign_plots
    from ..scenarios.build import build_setup
    from ..store.campaign_file import write_campaign_plan
    from ..store.csv_tables import write_burns_csv

    for name in _NOT_FOR_CAMPAIGNS + ("no_prebias", "resume"):
        if getattr(args, name, None):
            raise ValueError(f"--{name.replace('_', '-')}: scenario {scenario.name!r} has [[apogee_burn]] tables; its "
                             "campaign plan takes the burns and targets from them and runs in one process")
    if args.filter_method and not args.initial_from:
        raise ValueError(f"--filter-method {args.filter_method}: needs --initial-from RESULT_H5")
    html = bool(args.report) and str(args.report).lower().endswith((".html", ".htm"))
    if args.samples < 2:
        raise ValueError(f"--samples must be an integer >= 2 for the campaign Monte Carlo, got {args.samples}")
    products = {}
    if args.ccsds_dir:
        from pathlib import Path

        from ..store.paths import check_output

        if not Path(args.ccsds_dir).is_dir():
            raise FileNotFoundError(f"--ccsds-dir {args.ccsds_dir}: not an existing folder")
        products = {name: check_output(Path(args.ccsds_dir) / name, overwrite=args.overwrite, option="--ccsds-dir")
                    for name in ("campaign.opm", "burns.csv")}
    dispersions = None
    if args.dispersions:
        scenario, dispersions, _, _, _ = load_montecarlo_scenario(args.scenario, dispersions_file=args.dispersions)
    setup = build_setup(scenario)
    campaign = parse_campaign(scenario)
    estimate = None
    if args.initial_from:
        from ..firing.chain_restart import campaign_estimate

        estimate = campaign_estimate(args.initial_from, args.filter_method, setup)
    with progress_bar(members_to_fly(scenario, args.samples, estimate), args.quiet, "plan") as bar:
        run = run_campaign(scenario, setup, campaign, n_members=args.samples, seed=args.seed, dispersions=dispersions,
                           estimate=estimate, progress=bar.update)
    mc, chain = run.mc, run.chain
    constraints = campaign_constraints(campaign, setup, mc.nominal, scenario, manoeuvres=run.manoeuvres_to_fly,
                                       determinations=run.determinations_to_come)
    tables = dataclasses.replace(run_tables(run, scenario), constraints=constraint_rows(constraints),
                                 admissible=admissible_rows(constraints))
    write_campaign_plan(args.output, tables, overwrite=args.overwrite)
    burn_rows = campaign_burn_records(mc.nominal.records)
    if args.burns_csv:
        write_burns_csv(args.burns_csv, burn_rows)
    if products:
        write_plan_opm(products["campaign.opm"], scenario, setup, mc.nominal)
        write_burns_csv(products["burns.csv"], burn_rows)
    if mc.not_dispersed:
        import sys

        print(f"gtoattitude plan: warning: the campaign Monte Carlo does not apply [dispersions] "
              f"{', '.join(mc.not_dispersed)}", file=sys.stderr)
    if html:
        from ..firing.timeline import plan_timeline
        from ..outputs.decision_sheet import write_campaign_sheet

        # the plan's chain and campaign; restarted from an estimate, the scenario's own from its epoch
        flown = None if estimate is not None else (() if chain is None else chain.plans, mc.nominal)
        write_campaign_sheet(tables, args.report, timeline=plan_timeline(scenario, mc.nominal.records[-1].cutoff,
                                                                         chain=flown))
    print_with_plots(lambda plots: campaign_plan_text(tables) + "\n" + "".join(f"wrote {p}\n"
                                                                             for p in (plots or {}).values()),
                     lambda: write_campaign_plots(tables, args.plots, overwrite=args.overwrite) if args.plots else {},
                     report=None if html else args.report)
    if not args.quiet:
        print(propellant_budget(() if chain is None else chain.plans, mc.nominal.records, scenario.records).line())
        for path in [p for p in (args.report, args.burns_csv) if p] + list(products.values()):
            print(f"wrote {path}")
        print(f"wrote {args.output}; `gtoattitude summary {args.output}` reprints the plan")
    return no_go_exit(constraints, args.report_only)


def no_go_exit(constraints, report_only: bool) -> int:
    """0 when GO or ``report_only``; else one line on stderr and ``EXIT_NO_GO``."""
    import sys

    from ..firing.constraints import EXIT_NO_GO

    if constraints.go or report_only:
        return 0
    print(f"gtoattitude plan: NO-GO ({'; '.join(constraints.failed)}); exit code {EXIT_NO_GO} "
          "(--report-only: exit 0)", file=sys.stderr)
    return EXIT_NO_GO
