"""``gtoattitude filter SCENARIO -o filt.h5``: simulate truth and Sun-sensor data, run the EKF/UKF.

A scenario with ``[earth_sensors]`` is simulated with every sensor (Sun aspect, chord widths,
dihedral angles; the mounting biases as filter states, ``estimation/sensor_arcs.py``), in every
run of ``--runs N`` and ``--tuning`` too (scored on the common measurement schedule,
``filter_monte_carlo.monte_carlo``).
With ``--runs N`` the filters also run over N Monte Carlo truths and a consistency line is
printed per method (run 0 is the one written).  ``--tuning`` prints the tuning report of the
scenario's ``[tuning]`` grid instead.  ``--measurements FILE.csv`` filters measured data
instead of simulated ones, in one of two formats told apart by the header line:

* telemetry (``utc,sensor,type,value_deg``, ``estimation/telemetry.py``, the file that
  ``gtoattitude batch`` reads and writes): Sun aspect angles and, with the scenario's
  ``[earth_sensors]``, chord widths and dihedral angles; the filters then carry the estimated
  mounting biases as states (``estimation/sensor_arcs.py``).  Any bad row stops the run with the
  file and line;
* the older Sun-aspect list (``time_s,aspect_deg``, seconds from the scenario epoch): a row that
  is not two numbers is an error (file:line), numeric rows that cannot be used (NaN, an angle
  outside [0, 180] deg) are dropped and counted, and a file with no usable row is refused.

Measured data are filtered over their own arc (the truth propagated from the scenario epoch to
the last measurement); the estimate is dated at the last measurement, or carried across the
passes up to ``--report-epoch UTC`` when asked.
"""

from __future__ import annotations

import argparse

from ._options import SEED_HELP_NO_RESUME


def register(subparsers) -> None:
    """Add the ``filter`` command."""
    p = subparsers.add_parser(
        "filter", help="estimate the spin axis from simulated (or measured) Sun-sensor data with an EKF/UKF",
        description="Simulate the scenario's truth and Sun aspect-angle measurements, run the EKF and/or UKF "
                    "(and the RTS smoother) and write truth, measurements, estimates, covariances and "
                    "residuals to an HDF5 file (layout: gtoattitude/store/filter_file.py).")
    p.add_argument("scenario", help="built-in scenario name (e.g. filter-tuning, marecs-a) or path to a .toml file")
    p.add_argument("-o", "--output", help="output HDF5 file (default <scenario name>-filter.h5)")
    p.add_argument("--method", choices=("ekf", "ukf", "both"), help="filter(s) to run (default: the scenario's)")
    p.add_argument("--seed", type=int, help=SEED_HELP_NO_RESUME)
    p.add_argument("--runs", type=int, default=1, help="Monte Carlo runs for the consistency summary (default 1)")
    p.add_argument("--measurements", help="measured data: a telemetry CSV (utc,sensor,type,value_deg) or a list of "
                                          "Sun aspect angles (time_s,aspect_deg)")
    p.add_argument("--report-epoch", metavar="UTC",
                   help="with --measurements: carry the estimate from the last measurement across the passes up "
                        "to this UTC epoch (default: reported at the last measurement)")
    p.add_argument("--tuning", action="store_true", help="print the tuning report of the [tuning] grid; no file")
    p.add_argument("--overwrite", action="store_true", help="replace an existing output file")
    p.add_argument("--quiet", action="store_true", help="no progress, no summary lines")
    p.set_defaults(func=run, compiles=True)


def run(args: argparse.Namespace) -> int:
    """Validate, simulate, filter, write; returns the exit code."""
    from dataclasses import replace

    import numpy as np

    from ..estimation.config import load_filter_scenario
    from ..estimation.filter_monte_carlo import monte_carlo
    from ..estimation.sensor_arcs import EarthSetup
    from ..estimation.result import STATUS
    from ..store.filter_file import write_filter_file
    from ..outputs.filter_report import final_estimate_line
    from ..store.paths import check_output
    from ._options import default_output, run_seed
    from ._progress import bar, elapsed

    if args.runs < 1:
        raise ValueError(f"--runs must be >= 1, got {args.runs}")
    if args.report_epoch is not None and not args.measurements:
        raise ValueError(f"--report-epoch needs --measurements (simulated data end with the scenario's schedule), "
                         f"got --report-epoch {args.report_epoch!r} alone")
    seed = run_seed(args.seed)
    scenario, fsc = load_filter_scenario(args.scenario)
    from ..firing.known_burns import known_burns
    from ..firing.known_manoeuvres import known_manoeuvres

    manoeuvres = known_manoeuvres(scenario)
    burns = known_burns(scenario)
    if manoeuvres and not args.quiet:
        print(f"filter: the truth flies {len(manoeuvres)} [[manoeuvre]] (apogee "
              f"{', '.join(str(m.apogee) for m in manoeuvres)}) with its execution errors; the filters know the "
              "planned rotation and its execution covariance")
    if burns and not args.quiet:
        print(f"filter: the truth flies the campaign's {len(burns)} [[apogee_burn]] (after passes "
              f"{', '.join(str(b.passes_before) for b in burns)}): the orbit, inertia and spin rate after each, the "
              "axis held through it, no data from ignition to cut-off; the filters know the post-burn orbit")
    if args.method:
        fsc = replace(fsc, methods=("ekf", "ukf") if args.method == "both" else (args.method,))
    if args.tuning:
        from ..estimation.tuning import tuning_report

        earth = EarthSetup.from_scenario(scenario)
        if earth is not None and not args.quiet:
            print(f"filter --tuning: Sun and {len(earth.sensors)} Earth sensors, mounting biases as states (the "
                  "grid scales every row's assumed sigma)")
        cells = len(fsc.tuning_measurement_factors) * len(fsc.tuning_sigma_ln_factors)
        with bar(cells * fsc.tuning_runs * len(fsc.methods), "filter --tuning", unit="run", quiet=args.quiet) as b:
            reports = [tuning_report(scenario, fsc, seed=seed, method=method, progress=b.update, earth=earth,
                                     manoeuvres=manoeuvres, burns=burns) for method in fsc.methods]
        for report in reports:
            print(report.to_text())
        return 0
    output = check_output(args.output or default_output(scenario.name, "filter"), overwrite=args.overwrite,
                          option="-o", suffixes=(".h5",))
    measured = None
    earth = EarthSetup.from_scenario(scenario)
    if args.measurements:
        if args.runs > 1:
            raise ValueError("--runs needs simulated data; it cannot be used with --measurements")
        from ..estimation.measured import filter_measured_file, report_epoch_seconds

        report = None if args.report_epoch is None else report_epoch_seconds(scenario, fsc, args.report_epoch)
        with elapsed(f"filter: {' and '.join(fsc.methods).upper()} on the measurements of {args.measurements}",
                     quiet=args.quiet):
            truth, output_run, measured = filter_measured_file(scenario, fsc, args.measurements, seed=seed,
                                                               report_time=report, manoeuvres=manoeuvres,
                                                               burns=burns)
    elif args.runs == 1 and earth is not None:
        from ..estimation.filter_runs import simulate_truth
        from ..estimation.sensor_arcs import filter_simulated

        with elapsed(f"filter: simulating the truth, Sun and {len(earth.sensors)} Earth sensors, running the "
                     f"{' and '.join(fsc.methods).upper()}", quiet=args.quiet):
            truth = simulate_truth(scenario, fsc, n_runs=1, seed=seed, manoeuvres=manoeuvres, burns=burns)
            output_run = filter_simulated(truth, fsc, earth, 0, seed=seed)
    elif args.runs == 1:
        with elapsed(f"filter: simulating the truth and the data, running the {' and '.join(fsc.methods).upper()}",
                     quiet=args.quiet):
            mc = monte_carlo(scenario, fsc, n_runs=1, seed=seed, manoeuvres=manoeuvres, burns=burns)
        truth, output_run = mc.truth, mc.runs[0]
    else:
        if earth is not None and not args.quiet:
            print(f"filter: Sun and {len(earth.sensors)} Earth sensors in every run; consistency scored on the "
                  "measurement schedule and the passes (each run's estimate in force at each time)")
        with bar(args.runs, "filter", unit="run", quiet=args.quiet) as b:
            mc = monte_carlo(scenario, fsc, n_runs=args.runs, seed=seed, progress=b.update, earth=earth,
                             manoeuvres=manoeuvres, burns=burns)
        truth, output_run = mc.truth, mc.runs[0]
        if not args.quiet and args.runs > 1:
            for name, s in mc.summaries.items():
                lo, hi = s.anees_interval
                print(f"{name}: ANEES {s.anees_mean:.3f} (95 % interval [{lo:.3f}, {hi:.3f}]), mean NIS "
                      f"{s.anis_mean:.3f}, axis within 3 sigma {100 * s.within_3sigma:.2f} %, "
                      f"k within 3 sigma {100 * s.scale_factor_within_3sigma:.0f} % of runs, "
                      f"RMS axis error {np.degrees(s.rms_axis_error):.4f} deg, diverged {s.n_diverged}")
    write_filter_file(output, output_run, truth=None if measured is not None else truth, scenario_text=scenario.text,
                      scenario_name=scenario.name, scenario_source=scenario.source, seed=seed,
                      measurements_source=args.measurements or "simulated", epoch=truth.epoch,
                      overwrite=args.overwrite)
    if not args.quiet:
        for name, res in output_run.results.items():
            post = res.posterior
            print(final_estimate_line(name, status=int(res.status), status_name=STATUS[int(res.status)],
                                      message=res.message, n_measurements=len(output_run.data),
                                      n_gated=res.n_gated, spin_axis=post.spin_axis[-1],
                                      covariance=post.covariance[-1], scale_factor=float(post.scale_factor[-1]),
                                      state_names=res.state_names))
            dated = truth.epoch + np.timedelta64(int(round(float(post.time[-1]) * 1e9)), "ns")
            what = "the last measurement" if post.kind[-1] == 1 else "the last pass"
            print(f"{name}: estimate dated {np.datetime_as_string(dated, unit='s')}Z ({what})")
        print(f"wrote {output}")
    return 0
