"""The firing decision sheet of ``gtoattitude plan --report plan.html``: a plan's numbers as one page.

Sections: UTC timeline, target and pre-bias, the attitude determination used, the manoeuvre,
the pointing budget at ignition, the AMF burn and its Delta v consequence, constraint checks,
the constraints over every phase with the GO/NO-GO (``firing/constraints.py``), the timeline's
events table when one is given (``firing.timeline.plan_timeline``: the columns of
``store/timeline_csv.py``), and the scatter/ellipse plot.  A transfer campaign's sheet (:func:`build_campaign_sheet`, from the
campaign plan file's tables) has the manoeuvre chain's budget at the first ignition, the burns burn by burn, their pointing, Delta v and orbit
dispersion, the final orbit's and the constraints over each manoeuvre and burn.  Degrees and UTC here (an
edge); the page itself is rendered by ``outputs.sheet_html``.

The pointing budget (``firing/planning.py: budget_rows``) lists every dispersed term with its 1-sigma RMS
angle, its share, their root sum square and the full Monte Carlo's RMS; the terms add in
quadrature when the map is linear, and the sheet shows how far they do.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from .sheet_html import Section, Sheet, write_sheet
from ..models.vectors import angle_between
from ..firing.planning import FiringPlan
from ..firing.planning import budget_rows
from ..store.timeline_csv import COLUMNS, event_row
from .plan_report import admissible_text, constraint_rows, radec_text, utc_text, write_plan_plots


def _check(bad: bool) -> str:
    return "violated" if bad else "ok"


def _manoeuvre_section(m) -> Section:
    """The sheet's section of one ``ManoeuvrePlan``: path, pulses, checks along it."""
    s, ch = m.sequence, m.checks
    to = "to (given target)" if m.event.target is not None else "to (pre-biased target)"
    return Section(f"Reorientation manoeuvre at apogee {m.event.apogee}", (
        ("from (predicted)", radec_text(m.predicted_start)), (to, radec_text(m.target)),
        ("path", f"{s.path}, {np.degrees(s.length):.4f} deg"),
        ("pulses", f"{s.n_pulses} x {s.pulse_width * 1e3:.1f} ms, {np.degrees(s.delta):.4f} deg each"),
        ("firing phase from the Sun pulse", f"{np.degrees(s.phases[0]) % 360:.2f} deg"
         + ("" if s.path == "rhumb" else f" .. {np.degrees(s.phases[-1]) % 360:.2f} deg")),
        ("duration, propellant", f"{s.duration:.1f} s, {s.propellant * 1e3:.1f} g"),
        ("Sun aspect along the path", f"{np.degrees(ch.sun_aspect.min()):.2f} .. {np.degrees(ch.sun_aspect.max()):.2f} deg",
         _check(bool(ch.sun_violation.any()))),
        ("Earth sensor sees the Earth", f"{int((~ch.earth_violation).sum())} of {len(ch.earth_violation)} points",
         _check(bool(ch.earth_violation.any()))),
        ("eclipse during the manoeuvre", f"{int(ch.eclipse.sum())} of {len(ch.eclipse)} points",
         _check(bool(ch.eclipse.any()))),
    ))


def _constraints_section(constraints) -> Section:
    """The checks over every event's window, one row each, and the verdict."""
    sampling = "; ".join(f"{e.label}: {e.samples} samples" + ("" if e.samples == 1 else f" every {e.step:.3g} s")
                         for e in constraints.events)
    verdict = "GO" if constraints.go else "NO-GO: " + "; ".join(constraints.failed)
    return Section(f"Constraints over every phase: {'GO' if constraints.go else 'NO-GO'}",
                   table_header=("event", "check", "worst", "at", "allowed", "result"),
                   table_rows=tuple(tuple(r[:5]) + (r[5].upper() + r[6],) for r in constraint_rows(constraints)),
                   note=f"Plan {verdict}. Worst sample of each event's whole window ({sampling})."
                        + ("" if constraints.admissible is None else f" {admissible_text(constraints.admissible)}."))


def _timeline_section(timeline) -> Section:
    """The timeline's events, in the columns of the timeline CSV."""
    return Section("Timeline of events (UTC)", table_header=COLUMNS,
                   table_rows=tuple(event_row(e) for e in timeline.events),
                   note=f"From {utc_text(timeline.start)} to {utc_text(timeline.end)}: perigees, apogees, Earth and "
                        "Moon shadow (conical), station passes (geometric elevation above the mask), manoeuvres "
                        "and the burn (propagator/timeline.py).")


def _estimate_section(e) -> Section:
    """The attitude estimate a plan starts from (``firing.handoff.AttitudeEstimate``; single firing and campaign)."""
    k = "-" if e.scale_factor is None else f"{e.scale_factor:.4f} +- {e.scale_factor_sigma:.4f}"
    return Section("Attitude determination used", (
        ("source", e.source), ("determined axis", radec_text(e.spin_axis)),
        ("1-sigma major axis", f"{np.degrees(np.sqrt(np.linalg.eigvalsh(e.covariance)[1])):.4f} deg"),
        ("FMF scale factor", k)))


def build_sheet(plan: FiringPlan, images: tuple = (), timeline=None) -> Sheet:
    """The sheet of ``plan`` (plain data for ``outputs.sheet_html.render``); ``timeline`` adds its events table."""
    pb, stats = plan.prebias, plan.stats
    schedule = []
    if plan.estimate is not None:
        schedule.append(("attitude determination", utc_text(plan.estimate.epoch)))
    for m in plan.manoeuvres:
        schedule.append((f"reorientation (apogee {m.event.apogee})",
                         f"{utc_text(m.epoch)}, {m.sequence.duration:.0f} s"))
    if plan.firing_epoch is not None:
        schedule.append((f"apogee-motor firing (apogee {plan.firing_apogee})", utc_text(plan.firing_epoch)))
    sections = [Section("UTC timeline", tuple(schedule)),
                Section("Target and pre-bias", (
                    ("target attitude at ignition", radec_text(plan.target)),
                    ("pre-biased attitude" + (" (last manoeuvre's target)" if plan.manoeuvres else ""),
                     radec_text(pb.initial_axis)),
                    ("miss without pre-bias", f"{np.degrees(angle_between(pb.unbiased_final_axis, plan.target)):.4f} deg"),
                    ("re-run miss with pre-bias", f"{np.degrees(pb.miss):.2e} deg", _check(pb.miss > np.radians(0.01))),
                    ("predicted mean axis", radec_text(stats.mean_axis)),
                    ("99 % pointing-error cone", f"{np.degrees(plan.cone_99):.4f} deg (spin axis)"
                     + ("" if plan.burn is None else f", {np.degrees(plan.burn.cone_99):.4f} deg (dv with the burn terms)")),
                    ("1-sigma ellipse", "{:.4f} x {:.4f} deg".format(*np.degrees(stats.principal_sigmas))),
                    ("Monte Carlo", f"{plan.n_samples} samples, seed {plan.seed}"),
                ))]
    if plan.estimate is not None:
        sections.append(_estimate_section(plan.estimate))
    sections += [_manoeuvre_section(m) for m in plan.manoeuvres]
    if plan.sensitivity or plan.burn is not None:
        rows, rss, total = budget_rows(plan)
        table = tuple((name, f"{np.degrees(sigma):.4f}", f"{share:.1%}") for name, sigma, share in rows)
        sections.append(Section("Pointing budget at ignition", table_header=("term", "1 sigma (deg)", "share"),
                                table_rows=table + (("RSS of the terms", f"{np.degrees(rss):.4f}", ""),
                                                    ("Monte Carlo (all terms)", f"{np.degrees(total):.4f}", "100.0%")),
                                note="1 sigma: RMS pointing angle with only that term dispersed (burn terms: "
                                     "spinning-burn theory); RSS vs the full Monte Carlo shows how additive the "
                                     "terms are."))
    if plan.amf is not None:
        a, b = plan.amf, plan.amf.burn
        sections.append(Section("Apogee-motor burn (impulsive)", (
            ("target orbit", f"circular {np.linalg.norm(a.position) / 1e3:.1f} km, i {np.degrees(b.inclination):.4f} deg, "
                             f"node {np.degrees(b.raan):.4f} deg"),
            ("ideal thrust axis", radec_text(b.thrust_direction)), ("|dv|", f"{b.delta_v_norm:.2f} m/s"),
            ("dv penalty 50/90/99 %", " / ".join(f"{v:.2f}" for v in a.penalty.values()) + " m/s"),
            ("inclination error 50/90/99 %", " / ".join(f"{np.degrees(v):.4f}" for v in a.inclination_error.values())
             + " deg"),
            ("drift rate after the burn", f"{np.degrees(a.drift_rate_mean) * 86400:+.3f} +- "
                                          f"{np.degrees(a.drift_rate_std) * 86400:.3f} deg/day"))))
    if plan.conditions is not None:
        c = plan.conditions
        lo, hi = np.degrees(c.sun_aspect_limits)
        sections.append(Section("Firing conditions", (
            ("Sun aspect at ignition", f"{np.degrees(c.sun_aspect):.2f} deg (allowed {lo:.0f} .. {hi:.0f})",
             _check("sun aspect" in c.violations)),
            ("eclipse at ignition", "yes" if c.eclipse else "no", _check(c.eclipse)))))
    if plan.constraints is not None:
        sections.append(_constraints_section(plan.constraints))
    if timeline is not None:
        sections.append(_timeline_section(timeline))
    return Sheet(title=f"Firing decision sheet: {plan.scenario}, apogee {plan.firing_apogee}",
                 subtitle="EME2000 axes; osculating orbit at the firing apogee; all times UTC.",
                 sections=tuple(sections), images=images)


def write_decision_sheet(plan: FiringPlan, path, timeline=None) -> Path:
    """Write the sheet of ``plan`` (with its scatter/ellipse plot inline, and ``timeline``'s table) to ``path``."""
    with tempfile.TemporaryDirectory() as tmp:
        plots = write_plan_plots(plan, Path(tmp) / "plan")
        images = tuple((f"{name}", Path(p).read_bytes()) for name, p in plots.items())
    captions = {"scatter": "spin axis at ignition with 1/2/3-sigma ellipses",
                "histogram": "attitude change since the start", "sensitivity": "variance share by term"}
    images = tuple((captions.get(name, name), png) for name, png in images)
    return write_sheet(path, build_sheet(plan, images, timeline))


# ----------------------------------------------------------------------------------------------
# The transfer campaign (``plan`` on a scenario with [[apogee_burn]] tables)
# ----------------------------------------------------------------------------------------------

_SIGMAS = ("nominal", "mean", "sigma", "p99")


def _campaign_constraints_section(rows, admissible=()) -> Section:
    """The checks over each manoeuvre's and burn's window (the plan file's constraint rows), the verdict, the admissible
    axes."""
    from .campaign_report import allowed_band_text, admissible_line, violated_text

    failed = [f"{r['event']}: {r['check']}" for r in rows if r["decides"] and not r["ok"]]
    table = tuple((r["event"], r["check"], f"{r['worst']:.3f}" + (" deg" if r["unit"] == "deg" else ""),
                   r["at_utc"][:19], allowed_band_text(r),
                   ("OK" if r["ok"] else "VIOLATED" if r["decides"] else "NOT MET (does not decide)")
                   + violated_text(r)) for r in rows)
    windows = []
    for r in rows:
        text = f"{r['event']}: {r['start_utc'][:19]} .. {r['end_utc'][:19]}, {r['samples']} samples every {r['step_s']:g} s"
        if text not in windows:
            windows.append(text)
    verdict = "GO" if not failed else "NO-GO"
    return Section(f"Constraints over each manoeuvre and burn: {verdict}", table_header=("event", "check", "worst", "at", "allowed",
                                                                           "result"),
                   table_rows=table, note=f"Plan {verdict}" + (": " + "; ".join(failed) if failed else "")
                   + ". Worst sample of each burn's window, on the trajectory flown with the thrust, the axis held "
                     "along the thrust (" + "; ".join(windows) + ")."
                   + "".join(f" {admissible_line(a)}." for a in admissible))


def _chain_section(rows, determinations) -> Section:
    """The ``[[manoeuvre]]`` chain's budget at the first ignition (the plan file's chain rows), one row a budget."""
    from .closed_loop_report import budget_label, cone_ratio, determination_line

    table = tuple((budget_label(r), f"{r['cone_50_deg']:.4f}", f"{r['cone_99_deg']:.4f}",
                   f"{r['cone_99_error_deg']:.4f}" if r["n_samples"] else "-", f"{r['sigma_major_deg']:.4f}",
                   f"{r['sigma_minor_deg']:.4f}", f"{r['penalty_50_m_s']:.2f}", f"{r['penalty_99_m_s']:.2f}")
                  for r in rows)
    return Section("Manoeuvre chain to the first burn (axis at ignition)", table_header=(
        "budget", "50 % deg", "99 % deg", "99 % std error deg", "1s major deg", "1s minor deg", "dv 50 % m/s",
        "dv 99 % m/s"), table_rows=table,
        note=f"About the first burn's attitude; Delta v penalty 2 dv sin(theta/2), dv {rows[0]['delta_v_m_s']:.1f} "
             f"m/s. Closed loop: the manoeuvres after a determination planned from each member's determined axis; "
             f"open loop: without the determinations. 99 % cone MC / linear: {cone_ratio(rows):.3f} (standard error: "
             "rank interval)." + "".join(f" The {determination_line(d)}." for d in determinations))


def build_campaign_sheet(tables, images: tuple = (), timeline=None) -> Sheet:
    """The sheet of a campaign plan (``store.campaign_file.CampaignPlanTables``, edge units), burn by burn.

    Sections: the campaign (sample, errors), the ``[[manoeuvre]]`` chain's budget at the first ignition when the
    plan flew one (closed and open loop, Monte Carlo and linear; the determinations' 1-sigma), the nominal burns (ignition and cut-off UTC,
    duration, attitude RA/Dec EME2000, Delta v, propellant, arc loss, post-burn orbit osculating
    at cut-off), the pointing budget per burn, the Delta v and propellant dispersion, the orbit
    dispersion after each burn (the last: the final orbit), the constraints over each manoeuvre's and burn's
    window when evaluated, and ``timeline``'s events table when one is given.
    """
    from ..firing.plan_file import estimate_from_attributes
    from .campaign_report import ORBIT_ROWS

    h, burns, budget = tables.header, tables.burns, tables.budget
    sections = [Section("Campaign", (
        ("scenario", str(h["scenario_name"])), ("burns", f"{len(burns)} apogee-engine burns"),
        ("Monte Carlo", f"{h['n_members']} members ({h['n_completed']} completed), seed {h['seed']}"),
        ("execution errors per burn (1 sigma)", f"thrust {h['thrust_sigma_percent']:g} %, Isp "
                                                f"{h['isp_sigma_percent']:g} %, pointing {h['pointing_sigma_deg']:g} "
                                                "deg per axis"),
        ("dispersed", str(h["dispersed"]) or "nothing"),
    ) + ((("not applied by the campaign", str(h["not_dispersed"])),) if h["not_dispersed"] else ()))]
    estimate = estimate_from_attributes(h)
    if estimate is not None:
        sections.append(_estimate_section(estimate))
    if tables.chain:
        sections.append(_chain_section(tables.chain, tables.chain_determinations))
    sections.append(Section("Burns (nominal)", table_header=(
        "burn", "ignition UTC", "cut-off UTC", "duration s", "RA deg", "Dec deg", "dv m/s", "propellant kg",
        "loss m/s", "loss hp km", "loss i deg", "hp km", "ha km", "i deg", "node deg", "mass after kg"),
        table_rows=tuple((str(b["burn"]), b["ignition_utc"], b["cutoff_utc"], f"{b['duration_s']:.1f}",
                          f"{b['ra_deg']:.3f}", f"{b['dec_deg']:.3f}", f"{b['delta_v_m_s']:.2f}",
                          f"{b['propellant_kg']:.1f}", f"{b['arc_loss_delta_v_m_s']:.3f}",
                          f"{b['arc_loss_perigee_km']:.2f}", f"{b['arc_loss_inclination_deg']:.4f}",
                          f"{b['perigee_altitude_km']:.1f}", f"{b['apogee_altitude_km']:.1f}",
                          f"{b['inclination_deg']:.4f}", f"{b['raan_deg']:.3f}", f"{b['mass_after_kg']:.1f}")
                         for b in burns),
        note="Attitude: the thrust (spin) axis, EME2000. Post-burn orbit osculating at cut-off (altitudes above "
             "R_EARTH); arc loss: the finite burn minus the impulsive one of the same Delta v at its centre."))
    sections.append(Section("Pointing budget at ignition (deg)", table_header=(
        "burn", "axis 99 %", "axis 1s major", "axis 1s minor", "thrust 99 %", "thrust 1s major", "thrust 1s minor",
        "mean offset"), table_rows=tuple(
        (str(b["burn"]),) + tuple(f"{b[k]:.4f}" for k in ("axis_cone_deg", "axis_sigma_major_deg",
                                                         "axis_sigma_minor_deg", "pointing_cone_deg",
                                                         "pointing_sigma_major_deg", "pointing_sigma_minor_deg",
                                                         "pointing_mean_offset_deg")) for b in budget),
        note="Axis: the drift offset carried into the burn; thrust: the direction flown about the commanded one; "
             "mean offset: the angle of its mean from the commanded one."))
    sections.append(Section("Delta v and propellant per burn", table_header=(
        "burn", "dv m/s", "mean", "1 sigma", "99 %", "propellant kg", "mean", "1 sigma", "99 %"), table_rows=tuple(
        (str(b["burn"]),) + tuple(f"{b[f'delta_v_{s}_m_s']:.2f}" for s in _SIGMAS)
        + tuple(f"{b[f'propellant_{s}_kg']:.2f}" for s in _SIGMAS) for b in budget),
        note="Nominal, mean, 1 sigma and 99 % of |x - nominal| of the members."))
    for b in budget:
        last = b is budget[-1]
        title = f"Final orbit dispersion (after burn {b['burn']})" if last else f"Orbit after burn {b['burn']}"
        sections.append(Section(title, table_header=("", "nominal", "mean", "1 sigma", "99 % |x - nom|"),
                                table_rows=tuple((label,) + tuple(fmt.format(b[f"{key}_{s}"]) for s in _SIGMAS)
                                                 for key, label, fmt in ORBIT_ROWS),
                                note="Osculating at cut-off, EME2000; drift rate of the mean elements, deg/day "
                                     "eastward." if last else ""))
    if tables.constraints:
        sections.append(_campaign_constraints_section(tables.constraints, tables.admissible))
    if timeline is not None:
        sections.append(_timeline_section(timeline))
    return Sheet(title=f"Campaign decision sheet: {h['scenario_name']}, {len(burns)} burns",
                 subtitle="EME2000 axes; orbits osculating at each cut-off; all times UTC.",
                 sections=tuple(sections), images=images)


def write_campaign_sheet(tables, path, timeline=None) -> Path:
    """Write the campaign's sheet (with its per-burn orbit plot inline, and ``timeline``'s table) to ``path``."""
    from .campaign_report import write_campaign_plots

    with tempfile.TemporaryDirectory() as tmp:
        plots = write_campaign_plots(tables, Path(tmp) / "plan")
        images = tuple(("each burn's members: perigee altitude against inclination after the burn",
                        Path(p).read_bytes()) for p in plots.values())
    return write_sheet(path, build_campaign_sheet(tables, images, timeline))
