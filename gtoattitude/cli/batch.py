"""``gtoattitude batch SCENARIO``: batch least-squares attitude solution of a Sun + Earth-sensor arc.

Simulates the scenario's truth and measurements (Sun aspect angles of ``[sensor]``, chord widths
and dihedral angles of ``[earth_sensors]``), or reads measured telemetry (``--measurements``,
the CSV of ``estimation/telemetry.py``: UTC, sensor, type, value_deg), and prints the batch
solution (``estimation/batch.py``): the axis after each pass with its 1-sigma along and across
the Sun cone, the FMF scale factor k, the sensor biases, the correlation matrix, the condition
number and the edited rows; ``-o batch.h5`` writes the solution (``store/batch_file.py``), which
``summary`` prints and ``plan``/``montecarlo``/``manoeuvre --initial-from`` take as the initial
attitude distribution.  ``--write-measurements`` saves the simulated data as telemetry,
``--plot`` draws the observability figure (EKF on the same data: sigma and error along and across
the Sun cone against UTC), ``--filter`` runs the EKF with the biases as states and the RTS smoother on the same rows and
prints their difference from the batch in sigma, ``--runs N`` prints a Monte Carlo consistency
line, and
``--calibrate OUT.toml`` writes the scenario with ``atmosphere.density_multiplier`` scaled by
the fitted k (the kick is linear in the density) and a ``[dispersions.density_multiplier]``
log-normal of sigma_ln = sigma_k / k, for ``propagate``, ``montecarlo`` and ``plan``
on the remaining passes ("fly pass 1, calibrate, predict passes 2..n"); ``--passes N`` keeps
only the data before the N-th pass (N flown passes).
"""

from __future__ import annotations

import argparse

from ._options import SEED_HELP_NO_RESUME


def register(subparsers) -> None:
    """Add the ``batch`` command."""
    p = subparsers.add_parser(
        "batch", help="batch least-squares spin axis, FMF scale factor and sensor biases from a Sun + Earth-sensor arc",
        description="Fit the spin axis before the first pass, the FMF scale factor and the Earth-sensor biases to "
                    "simulated (or measured) Sun aspect, chord width and dihedral angles over the scenario's arc.")
    p.add_argument("scenario", help="built-in scenario name (e.g. marecs-a-ses) or path to a .toml file")
    p.add_argument("-o", "--output", metavar="H5", help="HDF5 batch file to write (default <scenario name>-batch.h5)")
    p.add_argument("--measurements", help="telemetry CSV (utc,sensor,type,value_deg) instead of simulated data")
    p.add_argument("--write-measurements", metavar="CSV", help="write the simulated measurements as telemetry")
    p.add_argument("--seed", type=int, help=SEED_HELP_NO_RESUME)
    p.add_argument("--runs", type=int, default=0, help="Monte Carlo runs for a consistency line (default 0)")
    p.add_argument("--passes", type=int, help="use only the data before this pass (number of flown passes)")
    p.add_argument("--plot", metavar="PNG", help="write the along/across-cone observability figure")
    p.add_argument("--filter", action="store_true",
                   help="also run the EKF (biases as states) and the RTS smoother on the same data and compare")
    p.add_argument("--calibrate", metavar="TOML", help="write the scenario with the density scaled by the fitted k")
    p.add_argument("--overwrite", action="store_true", help="replace existing output files")
    p.set_defaults(func=run)


def _check_outputs(args) -> None:
    from ..scenarios.loader import load_scenario
    from ..store.paths import check_output
    from ._options import default_output, run_seed

    args.seed = run_seed(args.seed)
    if args.output is None:
        args.output = default_output(load_scenario(args.scenario).name, "batch")
    for option, value, suffixes in (("-o", args.output, (".h5",)), ("--write-measurements", args.write_measurements,
                                    (".csv",)), ("--plot", args.plot, (".png",)), ("--calibrate", args.calibrate,
                                                                                   (".toml",))):
        if value:
            check_output(value, overwrite=args.overwrite, option=option, suffixes=suffixes)
    if args.measurements and args.write_measurements:
        raise ValueError("--write-measurements writes simulated data; it cannot be used with --measurements")
    if args.runs < 0:
        raise ValueError(f"--runs must be >= 0, got {args.runs}")


def run(args: argparse.Namespace) -> int:
    """Validate, simulate or read, fit, report; returns the exit code."""
    from ..estimation.batch_job import run_batch_job
    from ..outputs.batch_report import format_batch

    _check_outputs(args)
    from ..estimation.config import load_filter_scenario
    from ..firing.known_burns import known_burns
    from ..firing.known_manoeuvres import known_manoeuvres

    scenario = load_filter_scenario(args.scenario)[0]
    burns = known_burns(scenario)
    job = run_batch_job(args.scenario, measurements=args.measurements, passes=args.passes, seed=args.seed,
                        n_truth_runs=args.runs, manoeuvres=known_manoeuvres(scenario), burns=burns)
    if job.truth.burns:
        print(f"batch: the truth flies {len(job.truth.burns)} of the campaign's {len(burns)} [[apogee_burn]] in the "
              "arc (the orbit, inertia and spin rate after each, the axis held, no data from ignition to cut-off)")
    print(format_batch(job), end="")
    from ..store.batch_file import write_batch_file

    write_batch_file(args.output, job.result, job.measurements, pass_times=job.kicks.times, epoch=job.truth.epoch,
                     scenario_text=job.scenario.text, scenario_name=job.scenario.name,
                     scenario_source=job.scenario.source, seed=args.seed,
                     measurements_source=args.measurements or "simulated", overwrite=args.overwrite)
    print(f"wrote {args.output}")
    if args.write_measurements:
        from ..estimation.telemetry import format_telemetry
        from ..store.paths import write_text_atomic

        write_text_atomic(args.write_measurements, format_telemetry(job.measurements, job.truth.epoch))
        print(f"wrote {args.write_measurements} ({len(job.measurements)} rows)")
    if args.runs:
        from ..estimation.batch_job import batch_consistency
        from ..outputs.batch_report import format_consistency

        print(format_consistency(batch_consistency(job, args.runs, seed=args.seed)), end="")
    if args.plot or args.filter:
        from ..estimation.batch_job import ekf_on_batch_data

        filt = ekf_on_batch_data(job)
        if args.filter:
            from ..estimation.batch_job import smoother_comparison
            from ..outputs.batch_report import format_comparison

            print(format_comparison(filt, smoother_comparison(job, filt)), end="")
        if args.plot:
            _plot(job, filt, args)
    if args.calibrate:
        _calibrate(job, args)
    return 0 if job.result.status == 0 else 1


def _plot(job, filt, args) -> None:
    from ..estimation.batch_job import cone_track
    from ..outputs.filter_plots import plot_cone_observability

    track = cone_track(job, filt)
    path = plot_cone_observability(job.truth.epoch, track.times, track.sigma_along, track.sigma_across, args.plot,
                                   error_along=track.error_along, error_across=track.error_across,
                                   pass_times=job.kicks.times, title=f"{args.scenario}: EKF, Sun + Earth sensors",
                                   overwrite=args.overwrite)
    print(f"wrote {path}")


def _calibrate(job, args) -> None:
    from ..scenarios.calibration import calibrated_text
    from ..store.paths import write_text_atomic

    res = job.result
    k = float(res.scale_factor)
    sigma = float(res.sigma[res.names.index("k")]) if "k" in res.names else 0.0
    write_text_atomic(args.calibrate, calibrated_text(job.scenario, k, sigma))
    print(f"wrote {args.calibrate} (atmosphere.density_multiplier scaled by k = {k:.5f} +- {sigma:.5f})")
