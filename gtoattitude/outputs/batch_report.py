"""Text of a batch job (``estimation/batch_job.py``): the solution, its consistency, its comparison with the smoother."""

from __future__ import annotations

import math

import numpy as np

from ..estimation.batch import STATUS
from ..estimation.sensor_arcs import sigma_along_across
from ..models.vectors import radec_from_unit

_DEG = 180.0 / math.pi


def format_batch(job) -> str:
    """Status, residuals, the axis after each pass with its 1-sigma along and across the Sun cone, k, biases, correlations."""
    res, meas, truth = job.result, job.measurements, job.truth
    edited = int(res.edited.sum())
    lines = [f"batch: {STATUS[res.status]}{': ' + res.message if res.message else ''}",
             f"  {len(meas)} measurements {meas.counts()}, {edited} edited, chi2/M "
             f"{res.chi2 / max(len(meas) - edited, 1):.3f}, {res.n_iterations} iterations, "
             f"condition number {res.condition_number:.3g}"]
    if res.status == 1:
        return "\n".join(lines) + "\n"
    for i, z in enumerate(res.axes_after):
        ra, dec = (math.degrees(float(a)) for a in radec_from_unit(z))
        sun = meas.sun[min(np.searchsorted(meas.times, truth.pass_times[i]), len(meas) - 1)]
        along, across = sigma_along_across(res.covariance_after[i][:2, :2], z, sun)
        lines.append(f"  after pass {i + 1}: RA {ra:.4f} deg, Dec {dec:.4f} deg; 1-sigma along the Sun cone "
                     f"{along * _DEG:.4f} deg, across {across * _DEG:.4f} deg")
    for k, z in enumerate(res.axes_after_manoeuvre):
        ra, dec = (math.degrees(float(a)) for a in radec_from_unit(z))
        sigma = np.sqrt(np.diag(res.covariance_after_manoeuvre[k])[:2]) * _DEG
        lines.append(f"  after manoeuvre {k + 1}: RA {ra:.4f} deg, Dec {dec:.4f} deg; 1-sigma East {sigma[0]:.4f} deg, "
                     f"North {sigma[1]:.4f} deg")
    for j, name in enumerate(res.names):
        if name in ("d_1", "d_2") or name.startswith(("df_", "dm_")):
            continue
        scale, unit = (1.0, "") if name == "k" else (_DEG, " deg")
        value = res.scale_factor if name == "k" else res.biases[name]
        lines.append(f"  {name}: {value * scale:.5f} +- {res.sigma[j] * scale:.5f}{unit}")
    keep = [j for j, n in enumerate(res.names) if not n.startswith(("df_", "dm_"))]
    names = [res.names[j] for j in keep]
    lines.append("  correlation (" + ", ".join(names) + "):")
    for name, row in zip(names, res.correlation[np.ix_(keep, keep)]):
        lines.append(f"    {name:>14s} " + " ".join(f"{v:+.3f}" for v in row))
    return "\n".join(lines) + "\n"


def format_consistency(c) -> str:
    """One line: ANEES with its 95 % interval, biases within 3 sigma, the worst along-cone 1-sigma after contact."""
    lo, hi = c.interval
    return (f"monte carlo ({c.n_runs} runs): ANEES {c.anees:.3f} (95 % interval [{lo:.3f}, {hi:.3f}]), "
            f"biases within 3 sigma {c.biases_within_3sigma:.3f}, along-cone 1-sigma after the first contact max "
            f"{c.sigma_along_first_max * _DEG:.4f} deg\n")


def format_comparison(filt, comparison) -> str:
    """The EKF + RTS smoother's status and its difference from the batch, in sigmas."""
    text = (f"EKF + RTS smoother: status {filt.status}, {filt.n_gated} gated, {int((filt.flag == 2).sum())} not "
            f"processed; batch - smoothed axis after the passes: max {comparison.axis_sigma_max:.3f} sigma\n")
    if comparison.bias_sigma:
        text += "  batch - smoothed biases: " + ", ".join(f"{n} {d:+.3f} sigma"
                                                         for n, d in comparison.bias_sigma.items()) + "\n"
    return text
