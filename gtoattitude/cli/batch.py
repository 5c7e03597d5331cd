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
import math
from pathlib import Path


def register(subparsers) -> None:
    """Add the ``batch`` command."""
    p = subparsers.add_parser(
        "batch", help="batch least-squares spin axis, FMF scale factor and sensor biases from a Sun + Earth-sensor arc",
        description="Fit the spin axis before the first pass, the FMF scale factor and the Earth-sensor biases to "
                    "simulated (or measured) Sun aspect, chord width and dihedral angles over the scenario's arc.")
    p.add_argument("scenario", help="built-in scenario name (e.g. marecs-a-ses) or path to a .toml file")
    p.add_argument("-o", "--output", metavar="H5", help="write the solution to this HDF5 batch file")
    p.add_argument("--measurements", help="telemetry CSV (utc,sensor,type,value_deg) instead of simulated data")
    p.add_argument("--write-measurements", metavar="CSV", help="write the simulated measurements as telemetry")
    p.add_argument("--seed", type=int, help="random seed (default: fresh entropy)")
    p.add_argument("--runs", type=int, default=0, help="Monte Carlo runs for a consistency line (default 0)")
    p.add_argument("--passes", type=int, help="use only the data before this pass (number of flown passes)")
    p.add_argument("--plot", metavar="PNG", help="write the along/across-cone observability figure")
    p.add_argument("--filter", action="store_true",
                   help="also run the EKF (biases as states) and the RTS smoother on the same data and compare")
    p.add_argument("--calibrate", metavar="TOML", help="write the scenario with the density scaled by the fitted k")
    p.add_argument("--overwrite", action="store_true", help="replace existing output files")
    p.set_defaults(func=run)


def _check_outputs(args) -> None:
    from ..store.paths import check_output
    from ._options import check_seed

    check_seed(args.seed)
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
    import numpy as np

    from ..estimation import sensor_arcs as mixed
    from ..estimation.config import load_filter_scenario
    from ..estimation.filter_runs import simulate_truth
    from ..estimation.telemetry import format_telemetry, read_telemetry
    from ..store.paths import write_text_atomic

    _check_outputs(args)
    scenario, fsc = load_filter_scenario(args.scenario)
    setup = mixed.EarthSetup.from_scenario(scenario)
    if setup is None:
        raise ValueError(f"{scenario.source} has no [earth_sensors] table: batch fits Sun- and Earth-sensor data "
                         "(`gtoattitude filter` takes Sun-sensor data alone)")
    truth = simulate_truth(scenario, fsc, n_runs=max(args.runs, 1), seed=args.seed)
    if args.passes is not None and not 1 <= args.passes <= truth.pass_times.size:
        raise ValueError(f"--passes must be in [1, {truth.pass_times.size}], got {args.passes}")
    if args.measurements:
        rows = read_telemetry(args.measurements, epoch=truth.epoch, sensors=mixed.sensor_ids(setup))
        meas = mixed.from_telemetry(truth, rows, fsc, setup)
    else:
        meas, _ = mixed.simulate_run(truth, fsc, setup, 0, seed=args.seed)
    n_pass = truth.pass_times.size if args.passes is None else args.passes
    if args.passes is not None:
        end = truth.pass_times[args.passes] if args.passes < truth.pass_times.size else np.inf
        meas = meas.subset(meas.times < end)
    if len(meas) == 0:
        raise ValueError("no measurements in the arc to fit")
    kicks = _first_passes(truth.kicks, n_pass)
    res = mixed.run_batch(meas, kicks, fsc, setup, torques=truth.torques)
    _report(res, meas, truth, np)
    if args.output:
        from ..store.batch_file import write_batch_file

        write_batch_file(args.output, res, meas, pass_times=kicks.times, epoch=truth.epoch,
                         scenario_text=scenario.text, scenario_name=scenario.name, scenario_source=scenario.source,
                         seed=args.seed, measurements_source=args.measurements or "simulated",
                         overwrite=args.overwrite)
        print(f"wrote {args.output}")
    if args.write_measurements:
        write_text_atomic(args.write_measurements, format_telemetry(meas, truth.epoch))
        print(f"wrote {args.write_measurements} ({len(meas)} rows)")
    if args.runs:
        _monte_carlo(scenario, fsc, setup, truth, args, np)
    filt = _run_ekf(meas, kicks, truth.torques, fsc, setup, res) if (args.plot or args.filter) else None
    if args.filter:
        _compare(filt, res, setup, np)
    if args.plot:
        _plot(meas, kicks, filt, truth, args, np)
    if args.calibrate:
        _calibrate(scenario, res, args)
    return 0 if res.status == 0 else 1


def _first_passes(kicks, n):
    from dataclasses import replace

    fields = ("times", "a", "e", "perigee_frame", "rho_p", "H_p", "angular_momentum")
    return replace(kicks, **{f: getattr(kicks, f)[:n] for f in fields})


def _report(res, meas, truth, np):
    from ..estimation.batch import STATUS
    from ..estimation.sensor_arcs import sigma_along_across
    from ..models.vectors import radec_from_unit

    deg = 180.0 / math.pi
    print(f"batch: {STATUS[res.status]}{': ' + res.message if res.message else ''}")
    print(f"  {len(meas)} measurements {meas.counts()}, {int(res.edited.sum())} edited, chi2/M "
          f"{res.chi2 / max(len(meas) - int(res.edited.sum()), 1):.3f}, {res.n_iterations} iterations, "
          f"condition number {res.condition_number:.3g}")
    if res.status == 1:
        return
    for i, z in enumerate(res.axes_after):
        ra, dec = (math.degrees(float(a)) for a in radec_from_unit(z))
        t_mid = truth.pass_times[i]
        sun = meas.sun[min(np.searchsorted(meas.times, t_mid), len(meas) - 1)]
        along, across = sigma_along_across(res.covariance_after[i][:2, :2], z, sun)
        print(f"  after pass {i + 1}: RA {ra:.4f} deg, Dec {dec:.4f} deg; 1-sigma along the Sun cone "
              f"{along * deg:.4f} deg, across {across * deg:.4f} deg")
    for j, name in enumerate(res.names):
        if name in ("d_1", "d_2") or name.startswith("df_"):
            continue
        scale = 1.0 if name == "k" else deg
        unit = "" if name == "k" else " deg"
        value = res.scale_factor if name == "k" else res.biases[name]
        print(f"  {name}: {value * scale:.5f} +- {res.sigma[j] * scale:.5f}{unit}")
    keep = [j for j, n in enumerate(res.names) if not n.startswith("df_")]
    names = [res.names[j] for j in keep]
    print("  correlation (" + ", ".join(names) + "):")
    for j, row in zip(names, res.correlation[np.ix_(keep, keep)]):
        print(f"    {j:>14s} " + " ".join(f"{v:+.3f}" for v in row))


def _monte_carlo(scenario, fsc, setup, truth, args, np):
    from ..estimation.consistency import chi2_interval
    from ..estimation.sensor_arcs import ses_monte_carlo

    runs = ses_monte_carlo(scenario, fsc, setup, n_runs=args.runs, seed=args.seed, truth=truth)
    nees = np.array([r.nees for r in runs])
    lo, hi = chi2_interval(runs[0].dof, len(runs))
    bias = np.concatenate([np.abs(r.bias_z) for r in runs]) if runs[0].bias_z.size else np.zeros(0)
    along = np.degrees([r.sigma_along_first for r in runs])
    print(f"monte carlo ({len(runs)} runs): ANEES {nees.mean():.3f} (95 % interval [{lo:.3f}, {hi:.3f}]), "
          f"biases within 3 sigma {np.mean(bias < 3.0) if bias.size else 1.0:.3f}, along-cone 1-sigma after "
          f"the first contact max {along.max():.4f} deg")


def _run_ekf(meas, kicks, torques, fsc, setup, res):
    """EKF from the batch's axis with the filter's priors (axis, k, mounting biases) on the same data."""
    from ..estimation.config import InitialEstimate
    from ..estimation.ekf import run_ekf
    from ..estimation.engine import FilterProblem
    from ..estimation.sensor_arcs import filter_prior

    config, P0 = filter_prior(fsc, setup)
    initial = InitialEstimate(res.spin_axis0, P0, extra_biases=tuple([0.0] * len(config.extra_biases)))
    return run_ekf(FilterProblem(meas, kicks, 0.0, torques=torques), config, initial)


def _compare(filt, res, setup, np):
    from ..estimation.smoother import smooth
    from ..estimation.truth import axis_error

    sm = smooth(filt)
    nodes = np.flatnonzero(sm.kind == 2)
    worst = max(float(np.abs(axis_error(sm.spin_axis[j], res.axes_after[i])
                              / np.sqrt(np.diag(sm.covariance[j])[:2])).max()) for i, j in enumerate(nodes))
    print(f"EKF + RTS smoother: status {filt.status}, {filt.n_gated} gated, "
          f"{int((filt.flag == 2).sum())} not processed; batch - smoothed axis after the passes: max {worst:.3f} sigma")
    if setup is not None and setup.bias_names:
        sig = np.sqrt(np.diag(sm.covariance[0]))[-len(setup.bias_names):]
        diff = (np.array([res.biases[n] for n in setup.bias_names]) - sm.extra_bias[0]) / sig
        print("  batch - smoothed biases: " + ", ".join(f"{n} {d:+.3f} sigma" for n, d in zip(setup.bias_names, diff)))


def _plot(meas, kicks, filt, truth, args, np):
    from ..estimation.sensor_arcs import cone_directions, sigma_along_across
    from ..models.tangent_plane import tangent_basis
    from ..estimation.truth import axis_error
    from ..outputs.filter_plots import plot_cone_observability

    post = filt.posterior
    rows = np.flatnonzero(post.kind == 1)
    z = post.spin_axis[rows]
    sun = meas.sun[post.index[rows]]
    along, across = sigma_along_across(post.covariance[rows][:, :2, :2], z, sun)
    err_along = err_across = None
    if not args.measurements:
        e = axis_error(z, truth.axis_at(0, post.time[rows]))
        u_along, u_across = cone_directions(z, sun)
        B = tangent_basis(z)
        err_along = np.einsum("ki,kji,kj->k", e, B, u_along)
        err_across = np.einsum("ki,kji,kj->k", e, B, u_across)
    path = plot_cone_observability(truth.epoch, post.time[rows], along, across, args.plot, error_along=err_along,
                                   error_across=err_across, pass_times=kicks.times,
                                   title=f"{args.scenario}: EKF, Sun + Earth sensors", overwrite=args.overwrite)
    print(f"wrote {path}")


def _calibrate(scenario, res, args):
    import re

    from ..store.paths import write_text_atomic

    k = float(res.scale_factor)
    sigma = float(res.sigma[res.names.index("k")]) if "k" in res.names else 0.0
    text = scenario.text
    lines = text.splitlines()
    try:
        start = next(i for i, line in enumerate(lines) if line.strip() == "[atmosphere]")
    except StopIteration:
        raise ValueError(f"{scenario.source}: no [atmosphere] table to calibrate") from None
    end = next((i for i in range(start + 1, len(lines)) if lines[i].lstrip().startswith("[")), len(lines))
    note = f"# calibrated by `gtoattitude batch --calibrate`: FMF scale factor k = {k:.5f} +- {sigma:.5f} (1 sigma)"
    key = re.compile(r"^\s*density_multiplier\s*=\s*([^#]+)")
    for i in range(start + 1, end):
        m = key.match(lines[i])
        if m:
            lines[i] = f"density_multiplier = {float(m.group(1)) * k!r}"
            lines.insert(i, note)
            break
    else:
        lines[start + 1:start + 1] = [note, f"density_multiplier = {k!r}"]
    if any(line.strip() == "[dispersions.density_multiplier]" for line in lines):
        raise ValueError(f"{scenario.source}: already has [dispersions.density_multiplier]; --calibrate writes "
                         "its own (log-normal, sigma_ln = sigma_k / k), remove the table first")
    # the uncertainty of k for montecarlo/plan: log-normal about the calibrated multiplier,
    # sigma_ln = sigma_k / k to first order (the median is the nominal, i.e. the fitted value)
    lines += ["", "[dispersions.density_multiplier]",
              f"# calibrated by `gtoattitude batch --calibrate`: sigma_ln = sigma_k / k = {sigma:.5f} / {k:.5f}",
              'distribution = "lognormal"', f"sigma_ln = {sigma / k!r}"]
    out = Path(args.calibrate)
    write_text_atomic(out, "\n".join(lines) + "\n")
    print(f"wrote {out} (atmosphere.density_multiplier scaled by k = {k:.5f} +- {sigma:.5f})")
