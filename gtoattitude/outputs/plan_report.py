"""Text summaries of Monte Carlo runs and firing plans, and the plots that go with them.

``format_plan`` gives the one-page summary of ``gtoattitude plan`` (plain text, fixed width,
to paste into a report); ``format_run_summary`` the shorter one of ``gtoattitude montecarlo``.
``write_plan_plots`` / ``write_run_plots`` draw the PNGs of ``outputs/montecarlo_plots``.
Degrees here, radians everywhere else.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..models.tangent_plane import log_map
from ..store.montecarlo_file import read_attributes, read_datasets
from ..scenarios.records import toml_name
from .montecarlo_plots import plot_attitude_change_histogram, plot_firing_scatter, plot_sensitivity
from ..firing.reorientation import endpoint_covariance, path_direction_at_end
from ..propagator.loop.state import ACTIVE, STATUS
from ..models.vectors import angle_between, radec_from_unit
from ..firing.planning import AttitudeStatistics, FiringPlan, attitude_statistics, budget_rows, dispersion_ellipse

K_SIGMAS = (1, 2, 3)
GAUSS_CONTENT = {k: 1.0 - np.exp(-0.5 * k * k) for k in K_SIGMAS}  # 2-D Gaussian mass inside k sigma


def _engine(engine: str | None) -> str:
    return f", {engine}" if engine else ""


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


def format_plan(plan: FiringPlan, *, engine: str | None = "in-process", plots: dict | None = None) -> str:
    """One-page text summary of a firing plan (``engine`` None: read back from its file, not stated)."""
    pb, stats = plan.prebias, plan.stats
    ra, dec = radec_from_unit(plan.target)
    lines = [
        f"gtoattitude firing plan: scenario {plan.scenario}",
        "=" * 78,
        f"Firing apogee            {plan.firing_apogee} (after {plan.firing_apogee} perigee passes)",
        f"Target attitude          RA {np.degrees(ra):9.4f} deg   Dec {np.degrees(dec):+9.4f} deg",
        f"Monte Carlo              {plan.n_samples} samples, seed {plan.seed}{_engine(engine)}; file {plan.output}",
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
    lines += _operations_lines(plan) + _budget_lines(plan) + _constraint_lines(plan.constraints)
    if plan.sensitivity:
        lines += ["", "Sensitivity (variance share with only that input dispersed; Spearman rho with the",
                  "major / minor axis of the full ensemble)",
                  f"  {'input':28s} {'share':>9s} {'rho_major':>10s} {'rho_minor':>10s}"]
        for row in plan.sensitivity:
            rho = ("-", "-") if row.rank_correlation is None else tuple(f"{r:+.3f}" for r in row.rank_correlation)
            lines.append(f"  {row.name:28s} {row.variance_fraction:9.1%} {rho[0]:>10s} {rho[1]:>10s}")
        total = sum(r.variance_fraction for r in plan.sensitivity)
        lines.append(f"  {'sum (1 = additive)':28s} {total:9.1%}")
    if plots:
        lines += ["", "Plots: " + ", ".join(f"{name} {path}" for name, path in plots.items())]
    return "\n".join(lines) + "\n"


def utc_text(epoch) -> str:
    """``epoch`` as "YYYY-MM-DDTHH:MM:SS UTC"."""
    return f"{np.datetime_as_string(np.datetime64(epoch, 's'))} UTC"


def radec_text(z) -> str:
    """"RA 359.1388 deg, Dec -9.8255 deg" of a unit vector."""
    ra, dec = radec_from_unit(z)
    return f"RA {round(float(np.degrees(ra)), 4) % 360.0:.4f} deg, Dec {np.degrees(dec):+.4f} deg"


def _manoeuvre_lines(m) -> list[str]:
    """The pulse sequence and the checks along it of a ``ManoeuvrePlan``."""
    seq, ch = m.sequence, m.checks
    phases = f"{np.degrees(seq.phases[0]) % 360:.2f}" + (
        "" if seq.path == "rhumb" else f"..{np.degrees(seq.phases[-1]) % 360:.2f}")
    return [f"Reorientation manoeuvre at apogee {m.event.apogee} (start {utc_text(m.epoch)})",
            f"  from predicted axis     {_radec(m.predicted_start)}",
            f"  to target {'(given)     ' if m.event.target is not None else '(pre-biased)'}  {_radec(m.target)}",
            f"  path {seq.path}: length {_deg(seq.length)}, {seq.n_pulses} pulses of {seq.pulse_width * 1e3:.1f} ms "
            f"({_deg(seq.delta)} each), firing phase {phases} deg from the Sun pulse",
            f"  duration {seq.duration:.1f} s, propellant {seq.propellant * 1e3:.1f} g; planned end misses the "
            f"target by {_deg(m.planned_miss)}",
            f"  Sun aspect along the path {np.degrees(ch.sun_aspect.min()):.2f}..{np.degrees(ch.sun_aspect.max()):.2f} deg "
            f"(allowed {np.degrees(m.event.sun_aspect_limits[0]):.0f}..{np.degrees(m.event.sun_aspect_limits[1]):.0f}), "
            f"Earth aspect {np.degrees(ch.earth_aspect.min()):.2f}..{np.degrees(ch.earth_aspect.max()):.2f} deg",
            f"  violations: Sun aspect {int(ch.sun_violation.sum())}, Earth sensor blind {int(ch.earth_violation.sum())}, "
            f"eclipse {int(ch.eclipse.sum())} of {len(ch.eclipse)} points"]


def format_manoeuvre(plans, *, prebias=None, ends=None) -> str:
    """Text summary of ``gtoattitude manoeuvre``: each sequence, its checks and its execution-error dispersion.

    ``plans`` in apogee order; ``ends`` None or one (S, 3) array of dispersed end axes per plan.
    """
    lines = [f"gtoattitude manoeuvre: scenario {plans[0].model.label}", "=" * 78]
    for k, m in enumerate(plans):
        lines += ([""] if k else []) + _manoeuvre_lines(m)
        if prebias is not None and k == len(plans) - 1:
            lines += [f"  the target is the pre-bias for the firing target: its nominal drift to firing misses by "
                      f"{np.degrees(prebias.miss):.2e} deg"]
        if ends is not None:
            lines += _execution_lines(m, ends[k])
    return "\n".join(lines) + "\n"


def _execution_lines(m, ends) -> list[str]:
    """Dispersion of the end axes ``ends`` of manoeuvre plan ``m``, against the linear analysis."""
    seq = m.sequence
    along = path_direction_at_end(seq)
    basis = np.stack([along, np.cross(seq.axes[-1], along)], axis=-1)
    d = log_map(seq.axes[-1], basis, ends)
    cov = endpoint_covariance(seq, m.event.thrusters, m.event.errors)
    sd, sa = np.degrees(np.sqrt(np.var(d, axis=0))), np.degrees(np.sqrt(np.diag(cov)))
    radius = np.degrees(np.quantile(np.hypot(d[:, 0], d[:, 1]), 0.99))
    return [f"  execution errors ({len(ends)} dispersed sequences; linear analysis in brackets):",
            f"  1-sigma along the path {sd[0]:.4f} deg [{sa[0]:.4f}], across {sd[1]:.4f} deg [{sa[1]:.4f}]",
            f"  99 % of the end axes within {radius:.4f} deg of the planned end"]


def _budget_lines(plan: FiringPlan) -> list[str]:
    """The pointing budget table: term, 1 sigma, share, RSS vs the Monte Carlo, and the Delta v consequence."""
    if not plan.sensitivity and plan.burn is None:
        return []
    rows, rss, total = budget_rows(plan)
    dv = None if plan.amf is None else plan.amf.burn.delta_v_norm
    what = "spin axes of the Monte Carlo" + (" + burn terms" if plan.burn is not None else "")
    lines = ["", f"Pointing budget at ignition ({what}; 1 sigma = RMS angle with only that term dispersed)",
             f"  {'term':28s} {'1 sigma deg':>12s} {'share':>8s}" + ("" if dv is None else f" {'dv m/s':>8s}")]
    # dv consequence of a pointing error theta with the motor's fixed |dv|: the chord 2 |dv| sin(theta / 2)
    lines += [f"  {n:28s} {np.degrees(s):12.5f} {sh:8.1%}" + ("" if dv is None else f" {2 * dv * np.sin(s / 2):8.2f}")
              for n, s, sh in rows]
    lines += [f"  {'RSS of the terms':28s} {np.degrees(rss):12.5f}",
              f"  {'Monte Carlo, all terms':28s} {np.degrees(total):12.5f} {1.0:8.1%}"
              + ("" if dv is None else f" {2 * dv * np.sin(total / 2):8.2f}")]
    b = plan.burn
    if b is not None:
        lines += [f"  99 % cone of the dv direction {_deg(b.cone_99)}; burn terms sampled / analytic: " + ", ".join(
            f"{n} {b.sampled[n] / (np.sqrt(2.0) * s):.3f}" for n, s in b.terms.sigmas().items() if s > 0)]
    return lines


def estimate_lines(e) -> list[str]:
    """The attitude estimate a plan starts from (``firing.handoff.AttitudeEstimate``): its source (file, method,
    epoch), axis, 1-sigma major axis and FMF scale factor; the single-firing and the campaign plan print it."""
    major = np.sqrt(np.linalg.eigvalsh(e.covariance)[1])
    k = "" if e.scale_factor is None else f"; FMF scale factor {e.scale_factor:.4f} +- {e.scale_factor_sigma:.4f}"
    return [f"Initial attitude from    {e.source}",
            f"  determined axis {_radec(e.spin_axis)}, 1-sigma major {_deg(major)}{k}"]


def _operations_lines(plan: FiringPlan) -> list[str]:
    """Manoeuvre, AMF burn and firing conditions of a plan (empty when absent)."""
    lines = [] if plan.estimate is None else [""] + estimate_lines(plan.estimate)
    if plan.firing_epoch is not None:
        lines += ["", f"Firing apogee epoch      {utc_text(plan.firing_epoch)}"]
    c = plan.conditions
    if c is not None:
        flags = ", ".join(c.violations) or "none"
        lines.append(f"  at ignition: Sun aspect {np.degrees(c.sun_aspect):.2f} deg (allowed "
                     f"{np.degrees(c.sun_aspect_limits[0]):.0f}..{np.degrees(c.sun_aspect_limits[1]):.0f}), "
                     f"eclipse {'yes' if c.eclipse else 'no'}; violations: {flags}")
    for m in plan.manoeuvres:
        lines += [""] + _manoeuvre_lines(m)
    a = plan.amf
    if a is not None:
        b = a.burn
        lines += ["", "Apogee-motor burn (impulsive, osculating state at the firing apogee)",
                  f"  target orbit            circular r = {np.linalg.norm(a.position) / 1e3:.1f} km, inclination "
                  f"{np.degrees(b.inclination):.4f} deg, node {np.degrees(b.raan):.4f} deg",
                  f"  ideal thrust axis       {_radec(b.thrust_direction)}, |dv| {b.delta_v_norm:.2f} m/s",
                  "  dv penalty of the predicted pointing: "
                  + ", ".join(f"{q:.0%} {v:.2f} m/s" for q, v in a.penalty.items()),
                  "  inclination error: " + ", ".join(f"{q:.0%} {np.degrees(v):.4f} deg" for q, v in a.inclination_error.items()),
                  f"  drift rate after the burn {np.degrees(a.drift_rate_mean) * 86400:+.3f} "
                  f"+- {np.degrees(a.drift_rate_std) * 86400:.3f} deg/day (1 sigma)"]
    return lines


def _value_text(unit: str, x: float) -> str:
    return f"{x:.4f}" if unit == "-" else f"{np.degrees(x):.2f} deg"


def allowed_text(c) -> str:
    """The band of a ``constraints.Check`` in words (degrees)."""
    name = c.name
    if name in ("sun aspect", "power sun angle"):
        return f"{np.degrees(c.low):.0f}..{np.degrees(c.high):.0f} deg"
    if name.startswith("earth sensor") or name == "earth sensing":
        return f"chord >= {np.degrees(c.low):.1f} deg"
    if name.startswith("moon in field"):
        return f"> {np.degrees(c.low):.1f} deg off the scan cone"
    if name == "eclipse":
        return "Sun fully visible (1)"
    return "elevation above the mask >= 0 deg"


def violated_interval_text(c, samples: int) -> str:
    """" from <first> .. <last> failing sample UTC (<n> of <samples> samples)" of a failed ``constraints.Check``.

    "" when it passes.
    """
    if c.ok or np.isnat(c.violated_from):
        return ""
    return (f" from {utc_text(c.violated_from)} .. {utc_text(c.violated_to)} ({c.violated_samples} of "
            f"{samples} samples)")


def constraint_rows(constraints) -> list[tuple[str, ...]]:
    """(event, check, worst value, when UTC, allowed, result, violated interval) per check of a ``PlanConstraints``.

    The result is "ok", "violated", or "not met (does not decide)" for a check reported only; the
    violated interval :func:`violated_interval_text` ("" when ok).
    """
    return [(e.label, c.name, _value_text(c.unit, c.worst), utc_text(c.at), allowed_text(c),
             "ok" if c.ok else "violated" if c.decides else "not met (does not decide)",
             violated_interval_text(c, e.samples))
            for e in constraints.events for c in e.checks]


def _constraint_lines(constraints) -> list[str]:
    """The checks over every event's window and the GO/NO-GO (``firing.constraints``)."""
    if constraints is None:
        return []
    lines = ["", "Constraints over every phase (worst sample of each window)"]
    rows = iter(constraint_rows(constraints))
    for e in constraints.events:
        sampling = "one instant" if e.samples == 1 else f"{e.samples} samples every {e.step:.3g} s"
        lines.append(f"  {e.label}: {utc_text(e.start)} .. {utc_text(e.end)} ({sampling}): "
                     f"{'GO' if e.go else 'NO-GO'}")
        for _ in e.checks:
            _, name, worst, when, allowed, result, interval = next(rows)
            lines.append(f"    {name:24s} worst {worst:>11s} at {when}, allowed {allowed}: {result}{interval}")
    verdict = "GO" if constraints.go else "NO-GO (" + "; ".join(constraints.failed) + ")"
    lines.append(f"  plan: {verdict}")
    if constraints.admissible is not None:
        lines.append(f"  {admissible_text(constraints.admissible)}")
    return lines


def admissible_text(a) -> str:
    """One line on the nearest admissible burn axis of a ``constraints.AdmissibleAxis``."""
    if a.axis is None:
        return f"no admissible burn axis: {a.reason}"
    cost = "" if a.delta_v_penalty is None else (f"; dv penalty {a.delta_v_penalty:.2f} m/s, inclination error "
                                                 f"{np.degrees(a.inclination_error):+.4f} deg")
    return (f"nearest admissible burn axis {radec_text(a.axis)}, {np.degrees(a.offset):.2f} deg from the target "
            f"(search every {np.degrees(a.step):g} deg out to {np.degrees(a.max_offset):g} deg){cost}")


def _ellipses_deg(stats: AttitudeStatistics) -> dict:
    out = {}
    for k in K_SIGMAS:
        ra, dec = radec_from_unit(dispersion_ellipse(stats, k))
        out[k] = (np.degrees(ra), np.degrees(dec))
    return out


PLOT_SUFFIXES = {"scatter": "_scatter.png", "histogram": "_dz.png", "sensitivity": "_sensitivity.png"}


def plot_paths(stem, names, *, overwrite: bool) -> dict[str, Path]:
    """``<stem><suffix>`` of each plot in ``names``; refuses existing ones (without ``overwrite``) or a
    missing folder before anything is drawn."""
    stem = Path(stem)
    paths = {name: stem.with_name(stem.name + PLOT_SUFFIXES[name]) for name in names}
    stem.parent.mkdir(parents=True, exist_ok=True)
    existing = [p for p in paths.values() if p.exists()]
    if existing and not overwrite:
        raise FileExistsError(f"plot file {str(existing[0])!r} exists; use --overwrite to replace it")
    return paths


def _scatter_and_histogram(paths: dict, z, status, change, stats: AttitudeStatistics, target, title: str) -> dict:
    ok = status == ACTIVE
    ra, dec = radec_from_unit(z[ok])
    target_deg = None if target is None else tuple(float(np.degrees(x)) for x in radec_from_unit(target))
    plot_firing_scatter(paths["scatter"], ra_deg=np.degrees(ra), dec_deg=np.degrees(dec),
                        ellipses=_ellipses_deg(stats), mean_deg=stats.mean_ra_dec_deg, target_deg=target_deg,
                        title=title)
    plot_attitude_change_histogram(paths["histogram"], np.degrees(change[ok]), title=title)
    return paths


def write_plan_plots(plan: FiringPlan, stem, *, overwrite: bool = True) -> dict[str, Path]:
    """Scatter, |Δz| histogram and sensitivity bars of ``plan`` as ``<stem>_*.png``."""
    names = ("scatter", "histogram") + (("sensitivity",) if plan.sensitivity else ())
    paths = plot_paths(stem, names, overwrite=overwrite)
    arrays = read_datasets(plan.output, ["outputs/z_final", "outputs/status", "outputs/attitude_change"])
    title = f"{plan.scenario}: spin axis at apogee {plan.firing_apogee}, {plan.n_samples} samples"
    _scatter_and_histogram(paths, arrays["outputs/z_final"], arrays["outputs/status"],
                           arrays["outputs/attitude_change"], plan.stats, plan.target, title)
    if plan.sensitivity:
        plot_sensitivity(paths["sensitivity"], [r.name for r in plan.sensitivity],
                         [r.variance_fraction for r in plan.sensitivity],
                         title=f"{plan.scenario}: what drives the pointing error at apogee {plan.firing_apogee}")
    return paths


def run_statistics(path) -> tuple[dict, AttitudeStatistics | None, dict]:
    """Header, statistics of the final axes and of the attitude change of a Monte Carlo file.

    The statistics are None when fewer than two members completed every pass (e.g. all re-entered).
    """
    arrays = read_datasets(path, ["outputs/z_final", "outputs/status", "outputs/attitude_change"])
    ok = arrays["outputs/status"] == ACTIVE
    codes, counts = np.unique(arrays["outputs/status"], return_counts=True)
    summary = {"completed": int(ok.sum()),
               "status_counts": {STATUS.get(int(c), str(c)): int(n) for c, n in zip(codes, counts)}}
    if ok.sum() < 2:
        return read_attributes(path), None, summary
    change = arrays["outputs/attitude_change"][ok]
    summary.update(change_mean=float(change.mean()), change_q50=float(np.quantile(change, 0.5)),
                   change_q99=float(np.quantile(change, 0.99)))
    return read_attributes(path), attitude_statistics(arrays["outputs/z_final"], arrays["outputs/status"]), summary


def format_run_summary(path, *, engine: str | None = "in-process", plots: dict | None = None) -> str:
    """Short text summary of a Monte Carlo file (``engine`` None: read back, not stated)."""
    header, stats, summary = run_statistics(path)
    lines = [
        f"gtoattitude Monte Carlo: scenario {header['scenario']}, {header['n_samples']} samples, seed {header['seed']}, "
        f"{header['n_revolutions']} revolutions" + (f" ({engine})" if engine else ""),
        f"  dispersed inputs        {_toml_names(header['dispersed_inputs']) or '(none)'}",
        *(_statistics_lines(stats, summary) if stats is not None else [
            f"  statistics              none: {summary['completed']} of {header['n_samples']} members completed "
            "every pass (fewer than 2)"]),
        "  status                  " + ", ".join(f"{k} {v}" for k, v in summary["status_counts"].items()),
        f"  file                    {path}",
    ]
    if plots:
        lines.append("  plots                   " + ", ".join(str(p) for p in plots.values()))
    return "\n".join(lines) + "\n"


def _toml_names(dispersed: str) -> str:
    """The file's comma-separated SI input names as the TOML names them (``perigee_altitude_km``)."""
    return ",".join(toml_name(name) for name in dispersed.split(",")) if dispersed else ""


def _statistics_lines(stats: AttitudeStatistics, summary: dict) -> list[str]:
    return [f"  mean final axis         {_radec(stats.mean_axis)}", *_ellipse_lines(stats),
            f"  total attitude change   mean {_deg(summary['change_mean'])}, median {_deg(summary['change_q50'])}, "
            f"99 % {_deg(summary['change_q99'])}"]


def write_run_plots(path, stem, *, overwrite: bool = True) -> dict[str, Path]:
    """Scatter and |Δz| histogram of a Monte Carlo file as ``<stem>_*.png``."""
    header, stats, summary = run_statistics(path)
    if stats is None:
        raise ValueError(f"{str(path)!r}: nothing to plot, {summary['completed']} of {header['n_samples']} members "
                         "completed every pass (`gtoattitude summary` shows their status)")
    paths = plot_paths(stem, ("scatter", "histogram"), overwrite=overwrite)
    arrays = read_datasets(path, ["outputs/z_final", "outputs/status", "outputs/attitude_change"])
    title = f"{header['scenario']}: spin axis after {header['n_revolutions']} revolutions, {header['n_samples']} samples"
    return _scatter_and_histogram(paths, arrays["outputs/z_final"], arrays["outputs/status"],
                                  arrays["outputs/attitude_change"], stats, None, title)
