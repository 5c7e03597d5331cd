"""Text summaries of Monte Carlo runs and firing plans, and the plots that go with them.

``format_plan`` gives the one-page summary of ``gtoattitude plan`` (plain text, fixed width,
to paste into a report); ``format_run_summary`` the shorter one of ``gtoattitude montecarlo``.
``write_plan_plots`` / ``write_run_plots`` draw the PNGs of ``outputs/montecarlo_plots``.
Degrees here, radians everywhere else.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..outputs.montecarlo_hdf5 import read_attributes, read_datasets
from ..outputs.montecarlo_plots import plot_attitude_change_histogram, plot_firing_scatter, plot_sensitivity
from ..propagator.state import ACTIVE, STATUS
from ..models.vectors import angle_between, radec_from_unit
from .planning import AttitudeStatistics, FiringPlan, attitude_statistics, dispersion_ellipse

K_SIGMAS = (1, 2, 3)
GAUSS_CONTENT = {k: 1.0 - np.exp(-0.5 * k * k) for k in K_SIGMAS}  # 2-D Gaussian mass inside k sigma


def _radec(z) -> str:
    ra, dec = radec_from_unit(z)
    return f"RA {round(float(np.degrees(ra)), 4) % 360.0:9.4f} deg   Dec {np.degrees(dec):+9.4f} deg"


def _deg(x: float) -> str:
    return f"{np.degrees(x):.4g} deg"


def _ellipse_lines(stats: AttitudeStatistics) -> list[str]:
    major, minor = stats.principal_sigmas
    east, north = stats.principal_axes[:, 0]
    # orientation of the major axis: from North towards East
    pa = np.degrees(np.arctan2(east, north)) % 180.0
    cov = stats.covariance * np.degrees(1.0) ** 2
    lines = [
        f"  1-sigma semi-axes       major {_deg(major)}, minor {_deg(minor)}; major axis {pa:.1f} deg from North"
        " through East",
        f"  covariance (East, North) deg^2   [[{cov[0, 0]:.4e}, {cov[0, 1]:+.4e}], [{cov[1, 0]:+.4e}, {cov[1, 1]:.4e}]]",
    ]
    for k in K_SIGMAS:
        lines.append(f"  {k}-sigma ellipse         semi-axes {_deg(k * major)} x {_deg(k * minor)} "
                     f"(holds {GAUSS_CONTENT[k]:.1%} of a Gaussian)")
    return lines


def format_plan(plan: FiringPlan, *, engine: str = "in-process", plots: dict | None = None) -> str:
    """One-page text summary of a firing plan."""
    pb, stats = plan.prebias, plan.stats
    ra, dec = radec_from_unit(plan.target)
    lines = [
        f"gtoattitude firing plan: scenario {plan.scenario}",
        "=" * 78,
        f"Firing apogee            {plan.firing_apogee} (after {plan.firing_apogee} perigee passes)",
        f"Target attitude          RA {np.degrees(ra):9.4f} deg   Dec {np.degrees(dec):+9.4f} deg",
        f"Monte Carlo              {plan.n_samples} samples, seed {plan.seed}, {engine}; file {plan.output}",
        "",
        "Pre-bias (deterministic, all inputs nominal)",
        f"  without pre-bias the axis arrives at {_radec(pb.unbiased_final_axis)}"
        f" (miss {_deg(float(angle_between(pb.unbiased_final_axis, plan.target)))})",
        f"  pre-biased initial axis {_radec(pb.initial_axis)}",
        f"  re-run with pre-bias: miss {np.degrees(pb.miss):.2e} deg (requirement <= 0.01 deg), "
        f"{pb.iterations} Newton iterations",
        "",
        f"Predicted attitude at firing ({'with' if plan.prebias_applied else 'without'} pre-bias)",
        f"  mean axis               {_radec(stats.mean_axis)}",
        *_ellipse_lines(stats),
        "  pointing error vs target: "
        + ", ".join(f"{q:.0%} {_deg(v)}" for q, v in plan.miss_quantiles.items()),
        f"  99 % pointing-error cone half-angle: {_deg(plan.cone_99)}",
        f"  total attitude change since injection: mean {_deg(plan.attitude_change['mean'])}, "
        f"99 % {_deg(plan.attitude_change['q99'])}",
        f"  members used {stats.n_used}, excluded (re-entered or stopped early) {stats.n_failed}",
    ]
    if plan.sensitivity:
        lines += ["", "Sensitivity (variance share with only that input dispersed; Spearman rho with the",
                  "major / minor axis of the full ensemble)",
                  f"  {'input':24s} {'share':>9s} {'rho_major':>10s} {'rho_minor':>10s}"]
        for row in plan.sensitivity:
            rho = ("-", "-") if row.rank_correlation is None else tuple(f"{r:+.3f}" for r in row.rank_correlation)
            lines.append(f"  {row.name:24s} {row.variance_fraction:9.1%} {rho[0]:>10s} {rho[1]:>10s}")
        total = sum(r.variance_fraction for r in plan.sensitivity)
        lines.append(f"  {'sum (1 = additive)':24s} {total:9.1%}")
    if plots:
        lines += ["", "Plots: " + ", ".join(f"{name} {path}" for name, path in plots.items())]
    return "\n".join(lines) + "\n"


def _ellipses_deg(stats: AttitudeStatistics) -> dict:
    out = {}
    for k in K_SIGMAS:
        ra, dec = radec_from_unit(dispersion_ellipse(stats, k))
        out[k] = (np.degrees(ra), np.degrees(dec))
    return out


def _scatter_and_histogram(stem: Path, z, status, change, stats: AttitudeStatistics, target, title: str) -> dict:
    ok = status == ACTIVE
    ra, dec = radec_from_unit(z[ok])
    target_deg = None if target is None else tuple(float(np.degrees(x)) for x in radec_from_unit(target))
    paths = {"scatter": stem.with_name(stem.name + "_scatter.png"), "histogram": stem.with_name(stem.name + "_dz.png")}
    plot_firing_scatter(paths["scatter"], ra_deg=np.degrees(ra), dec_deg=np.degrees(dec),
                        ellipses=_ellipses_deg(stats), mean_deg=stats.mean_ra_dec_deg, target_deg=target_deg,
                        title=title)
    plot_attitude_change_histogram(paths["histogram"], np.degrees(change[ok]), title=title)
    return paths


def write_plan_plots(plan: FiringPlan, stem) -> dict[str, Path]:
    """Scatter, |Δz| histogram and sensitivity bars of ``plan`` as ``<stem>_*.png``."""
    arrays = read_datasets(plan.output, ["outputs/z_final", "outputs/status", "outputs/attitude_change"])
    title = f"{plan.scenario}: spin axis at apogee {plan.firing_apogee}, {plan.n_samples} samples"
    stem = Path(stem)
    paths = _scatter_and_histogram(stem, arrays["outputs/z_final"], arrays["outputs/status"],
                                   arrays["outputs/attitude_change"], plan.stats, plan.target, title)
    if plan.sensitivity:
        paths["sensitivity"] = stem.with_name(stem.name + "_sensitivity.png")
        plot_sensitivity(paths["sensitivity"], [r.name for r in plan.sensitivity],
                         [r.variance_fraction for r in plan.sensitivity],
                         title=f"{plan.scenario}: what drives the pointing error at apogee {plan.firing_apogee}")
    return paths


def run_statistics(path) -> tuple[dict, AttitudeStatistics, dict]:
    """Header, statistics of the final axes and of the attitude change of a Monte Carlo file."""
    arrays = read_datasets(path, ["outputs/z_final", "outputs/status", "outputs/attitude_change"])
    stats = attitude_statistics(arrays["outputs/z_final"], arrays["outputs/status"])
    ok = arrays["outputs/status"] == ACTIVE
    change = arrays["outputs/attitude_change"][ok]
    codes, counts = np.unique(arrays["outputs/status"], return_counts=True)
    summary = {"change_mean": float(change.mean()), "change_q50": float(np.quantile(change, 0.5)),
               "change_q99": float(np.quantile(change, 0.99)),
               "status_counts": {STATUS.get(int(c), str(c)): int(n) for c, n in zip(codes, counts)}}
    return read_attributes(path), stats, summary


def format_run_summary(path, *, engine: str = "in-process", plots: dict | None = None) -> str:
    """Short text summary of a Monte Carlo file."""
    header, stats, summary = run_statistics(path)
    lines = [
        f"gtoattitude Monte Carlo: scenario {header['scenario']}, {header['n_samples']} samples, seed {header['seed']}, "
        f"{header['n_revolutions']} revolutions ({engine})",
        f"  dispersed inputs        {header['dispersed_inputs'] or '(none)'}",
        f"  mean final axis         {_radec(stats.mean_axis)}",
        *_ellipse_lines(stats),
        f"  total attitude change   mean {_deg(summary['change_mean'])}, median {_deg(summary['change_q50'])}, "
        f"99 % {_deg(summary['change_q99'])}",
        "  status                  " + ", ".join(f"{k} {v}" for k, v in summary["status_counts"].items()),
        f"  file                    {path}",
    ]
    if plots:
        lines.append("  plots                   " + ", ".join(str(p) for p in plots.values()))
    return "\n".join(lines) + "\n"


def write_run_plots(path, stem) -> dict[str, Path]:
    """Scatter and |Δz| histogram of a Monte Carlo file as ``<stem>_*.png``."""
    header, stats, _ = run_statistics(path)
    arrays = read_datasets(path, ["outputs/z_final", "outputs/status", "outputs/attitude_change"])
    title = f"{header['scenario']}: spin axis after {header['n_revolutions']} revolutions, {header['n_samples']} samples"
    return _scatter_and_histogram(Path(stem), arrays["outputs/z_final"], arrays["outputs/status"],
                                  arrays["outputs/attitude_change"], stats, None, title)
